#pragma once
// The classical global baseline a user would reach for: FPFH features, PCL's
// SampleConsensusPrerejective (RANSAC with polygon pre-rejection), then the same
// GICP the product uses. PCL's templates stay in fpfh_ransac.cpp.

#include <cstdint>
#include <memory>

#include "r3pm/common/types.h"

namespace r3pm::bench {

// Lengths are multiples of the voxel, itself a fraction of the target's
// bounding-box diagonal, as in Open3D's recipe (open3d_baselines.h).
struct FpfhSettings {
  double voxel_fraction = 0.05;       // voxel grid of both sides (centroid per voxel)
  double normal_radius = 2;           // normals from the neighbours within 2 voxels
  double feature_radius = 5;          // FPFH support
  int max_iterations = 10000;         // RANSAC hypotheses
  int samples = 3;                    // correspondences per hypothesis
  int correspondence_randomness = 3;  // pick among this many nearest features
  double similarity = 0.9;            // edge-length ratio of the pre-rejection test
  double inlier_distance = 1.5;       // inlier threshold of the consensus
  double inlier_fraction = 0.25;      // a hypothesis must explain this share of the source
};

// The CAD side's features, computed once per model as a deployment would.
class FpfhTarget {
 public:
  static std::shared_ptr<const FpfhTarget> Build(const Points& target,
                                                 const FpfhSettings& settings);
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
  double features_ms = 0;  // source downsampling, normals and FPFH
  double ransac_ms = 0;
};

// Deterministic for a seed (PCL's RANSAC draws from rand(), reseeded here; not
// thread-safe for that reason).
FpfhResult FpfhRansac(const Points& source, const FpfhTarget& target, const FpfhSettings& settings,
                      uint64_t seed);

}  // namespace r3pm::bench
