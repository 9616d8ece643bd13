#pragma once
// Stage 4: local refinement (Generalized-ICP, or point-to-point ICP) from the
// coarse estimate. PCL builds the covariances and runs ICP and its own GICP; its
// templates live in one translation unit behind this interface.

#include <memory>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/radius_grid.h"

namespace r3pm {

enum class FineMethod { kNone, kGicp, kIcp };
const char* ToString(FineMethod method);
FineMethod FineMethodFromString(
    const std::string& text);  // "gicp" | "icp" | "none"; throws otherwise

// How GICP minimises its cost over each set of correspondences: one
// Gauss-Newton step on the linearized cost (R3PM's), or PCL's BFGS passes
// (the PCL baselines of r3pm-bench). docs/TUNING.md compares the two.
enum class GicpSolver { kGaussNewton, kBfgs };

// Distances are in the units of the clouds passed in; the pipeline passes clouds
// normalized to the CAD model's unit sphere, so 0.1 means 10 % of the model radius.
struct FineSettings {
  FineMethod method = FineMethod::kGicp;
  double max_correspondence_distance = 0.1;  // pairs farther apart are ignored
  int max_iterations = 30;                   // outer ICP iterations
  // Converged when an iteration moves the translation by less than this (1e-4 of the
  // model radius: 5 um on a 100 mm part). PCL's own 1e-8 default never triggers on
  // noisy scans, so every request would run all iterations.
  double transformation_epsilon = 1e-4;
  // ICP only (PCL's GICP ignores it): stop when the mean squared error changes less.
  double euclidean_fitness_epsilon = 1e-8;
  int covariance_neighbors = 20;  // GICP: neighbours per local covariance (PCL's default)
  // GICP: converged when no rotation-matrix entry changes by more than this (~0.03 deg).
  double rotation_epsilon = 5e-4;
  GicpSolver gicp_solver = GicpSolver::kGaussNewton;
};

// GICP's per-point covariances (PCL's estimator: singular values 1, 1, epsilon).
using Covariances = std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>>;

// What depends only on the CAD model (its cloud, KD-tree and GICP covariances),
// built once when the CAD library loads and shared read-only by all requests.
class FineTarget {
 public:
  // Covariances are always built (requests may pick GICP or ICP), with
  // settings.covariance_neighbors. Throws r3pm::Error (kInvalidArgument) on non-finite
  // points, fewer points than covariance_neighbors, or invalid settings.
  static std::shared_ptr<const FineTarget> Build(const Points& target,
                                                 const FineSettings& settings);
  ~FineTarget();
  const KdTree& tree() const;  // over the target points, in their order
  // The same points at settings.max_correspondence_distance: the correspondences
  // of R3PM's GICP when a request keeps that distance.
  const RadiusGrid& grid() const;
  const Covariances& covariances() const;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit FineTarget(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// What depends only on the scan (its cloud, KD-tree and, for GICP, covariances),
// built once per request and shared by every probe of the hypotheses stage, so a
// probe pays for the iterations alone.
class FineSource {
 public:
  // Covariances are built when settings.method is GICP, with
  // settings.covariance_neighbors. Throws r3pm::Error (kInvalidArgument) on
  // invalid settings, non-finite points, or fewer than the method needs
  // (covariance_neighbors for GICP, 3 for ICP).
  static std::shared_ptr<const FineSource> Build(const Points& source,
                                                 const FineSettings& settings);
  ~FineSource();
  const Points& points() const;
  const Covariances* covariances() const;  // null unless built for GICP
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit FineSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct FineResult {
  Eigen::Matrix4f transform = Eigen::Matrix4f::Identity();  // source -> target
  // Stopped by an epsilon criterion before max_iterations (PCL itself also calls
  // running out of iterations "converged"; we do not).
  bool converged = false;
  int iterations = 0;
  // PCL's fitness score: mean squared nearest-neighbour distance over the source
  // points within max_correspondence_distance; +infinity when none is.
  double mean_squared_error = 0.0;
};

// Thread-safe: each call has its own PCL registration object; `target` is only read.
// The target covariances are those built with the FineTarget's covariance_neighbors;
// `settings.covariance_neighbors` applies to the source side.
// kNone returns `initial` (converged, 0 iterations, mean_squared_error 0: not evaluated).
// If PCL's optimizer yields a non-finite transform, `initial` is returned, not converged.
// Throws r3pm::Error (kInvalidArgument) on invalid settings, a non-rigid or non-finite
// `initial`, non-finite source points, or too few of them (fewer than
// covariance_neighbors for GICP, 3 for ICP).
FineResult RefineAlignment(const Points& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings);

// The same from a prepared source: identical results, without rebuilding its
// KD-tree and covariances. Throws kInvalidArgument as above, and when `settings`
// asks for GICP (or other covariance_neighbors) than `source` was built for.
FineResult RefineAlignment(const FineSource& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings);

}  // namespace r3pm
