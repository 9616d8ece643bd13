#pragma once
// The shared quality figures of ARCHITECTURE §5. One implementation, used by the
// CLI, the server, the benchmark and the tests.

#include <optional>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

struct AlignmentQuality {
  double tau = 0.0;                   // inlier distance used
  double fitness = 0.0;               // |{x in X~ : d(x, Y) < tau}| / |X~| (Open3D's definition)
  std::optional<double> inlier_rmse;  // sqrt(mean d^2 over inliers); empty when there are none
  Eigen::Index inliers = 0;
  double chamfer = 0.0;  // mean_x d(x, Y) + mean_y d(y, X~), distances not squared
};

// Scores an aligned source X~ against the target Y. `target_tree` must be built
// on `target` (checked by size only). Builds a tree on X~ for the Chamfer term.
// Sums run in double over the per-point results, so the figures do not depend
// on `threads`. Throws kInvalidArgument on empty clouds, a non-finite point, or
// tau <= 0 / non-finite.
// `chamfer_target`, when given, stands in for Y in Chamfer's mean_y d(y, X~) term: an
// evenly drawn subset of a very dense target gives the same mean at a fraction of the cost.
AlignmentQuality EvaluateAlignment(const Points& aligned_source, const Points& target,
                                   const KdTree& target_tree, double tau, int threads = 1,
                                   const Points* chamfer_target = nullptr);

// Relative rotation error in degrees: arccos(clamp((tr(R_gt R_est^T) - 1) / 2)).
// Both throw on a non-finite entry.
double RotationErrorDeg(const Eigen::Matrix3d& r_gt, const Eigen::Matrix3d& r_est);
// Relative translation error ||t_gt - t_est||.
double TranslationError(const Eigen::Vector3d& t_gt, const Eigen::Vector3d& t_est);

}  // namespace r3pm
