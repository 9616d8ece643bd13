#pragma once
// Open3D's own global registration recipe (its tutorial's), from Debian's
// libopen3d-dev: voxel downsampling, hybrid-search normals and FPFH, then RANSAC
// on feature matches or Fast Global Registration, then point-to-plane ICP on the
// downsampled clouds. Open3D's headers stay in open3d_baselines.cpp; nothing
// here but our own types.

#include <cstdint>
#include <memory>

#include "r3pm/common/types.h"

namespace r3pm::bench {

enum class Open3dGlobal { kRansac, kFgr };

// Lengths are multiples of the voxel, itself a fraction of the target's
// bounding-box diagonal (the method's name carries the fraction).
struct Open3dSettings {
  double normal_radius = 2;  // hybrid search: within 2 voxels, at most 30 neighbours
  int normal_neighbors = 30;
  double feature_radius = 5;  // FPFH: within 5 voxels, at most 100 neighbours
  int feature_neighbors = 100;
  double ransac_distance = 1.5;  // inlier distance, and the distance checker's
  double edge_length = 0.9;      // the edge-length checker's similarity
  int ransac_iterations = 100000;
  double ransac_confidence = 0.999;
  double fgr_distance = 0.5;
  // Graduated non-convexity off: what the tutorial runs, as Open3D's Python
  // binding defaults to false (its C++ header to true).
  bool fgr_decrease_mu = false;
  double icp_distance = 0.4;
  // OpenMP threads of Open3D's parallel loops during a call. RANSAC is
  // reproducible for a seed only with one: its threads share one random engine.
  int threads = 1;
};

// The CAD side, computed once per model: the downsampled target with normals
// and features. Open3D's calls take no prebuilt KD-tree, so the trees on the
// target's points and features are built inside each registration.
class Open3dTarget {
 public:
  static std::shared_ptr<const Open3dTarget> Build(const Points& target, double voxel_fraction,
                                                   const Open3dSettings& settings);
  ~Open3dTarget();
  double voxel() const;         // the edge, in the target's units
  Eigen::Index points() const;  // after downsampling
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit Open3dTarget(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct Open3dResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // source -> target
  double features_ms = 0;  // the source's downsampling, normals and FPFH
  double global_ms = 0;    // RANSAC or FGR, feature matching included
  double icp_ms = 0;
  double global_fitness = 0;  // Open3D's: the share of source points within the inlier distance
};

// Reproducible for a seed (Open3D's global random engine is reseeded here, so
// not thread-safe) when settings.threads is 1. Throws on fewer than 3 source points.
Open3dResult Open3dRegister(Open3dGlobal global, const Points& source, const Open3dTarget& target,
                            const Open3dSettings& settings, uint64_t seed);

// The seed Open3D's engine is given for `seed` (it takes an int), for a reference run.
int Open3dSeed(uint64_t seed);

}  // namespace r3pm::bench
