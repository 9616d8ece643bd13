#pragma once
// The classical global baseline a user would reach for: FPFH features, PCL's
// SampleConsensusPrerejective (RANSAC with polygon pre-rejection), then the same
// GICP the product uses. PCL's templates stay in fpfh_ransac.cpp.

#include <cstdint>
#include <memory>

#include "r3pm/common/types.h"

namespace r3pm::bench {

// Distances in the target's unit-sphere units.
struct FpfhSettings {
  Eigen::Index points = 1024;         // random subsample of each side the features are built on
  int normal_neighbors = 15;          // k-nearest normals (robust to uneven density)
  double feature_radius = 0.25;       // FPFH support, about 5 point spacings at 1024 points
  int max_iterations = 10000;         // RANSAC hypotheses
  int samples = 3;                    // correspondences per hypothesis
  int correspondence_randomness = 3;  // pick among this many nearest features
  double similarity = 0.9;            // edge-length ratio of the pre-rejection test
  double inlier_distance = 0.05;      // inlier threshold of the consensus
  double inlier_fraction = 0.25;      // a hypothesis must explain this share of the source
};

// The CAD side's features, computed once per model as a deployment would.
class FpfhTarget {
 public:
  static std::shared_ptr<const FpfhTarget> Build(const Points& target, const FpfhSettings& settings,
                                                 uint64_t seed);
  ~FpfhTarget();
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit FpfhTarget(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct FpfhResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // source -> target
  bool found = false;      // RANSAC returned a hypothesis that passed its tests
  double features_ms = 0;  // source normals + FPFH
  double ransac_ms = 0;
};

// Deterministic for a seed (PCL's RANSAC draws from rand(), reseeded here; not
// thread-safe for that reason).
FpfhResult FpfhRansac(const Points& source, const FpfhTarget& target, const FpfhSettings& settings,
                      uint64_t seed);

}  // namespace r3pm::bench
