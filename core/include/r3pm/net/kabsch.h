#pragma once
// Weighted rigid fit (Arun et al. 1987; RPMNet's compute_rigid_transform):
// paper Sec. 3.4, the closed-form step after Eq. (estimate corr).

#include <Eigen/Core>
#include <string>

#include "r3pm/common/types.h"

namespace r3pm {

// Below this total weight the matches are "nothing matched": the 1e-5 of the
// weight normalization would otherwise pull both centroids toward the origin.
inline constexpr double kMinKabschTotalWeight = 1e-4;
// A point counts as matched when its weight exceeds this fraction of the total.
inline constexpr double kMinKabschPointWeightFraction = 1e-6;

// "" when (source, target, weights) determine a rigid transform, else why not:
// mismatched sizes, non-finite values, negative weights, total weight below
// kMinKabschTotalWeight, or fewer than 3 points with weight.
std::string KabschDegeneracy(const Points& source, const Points& target,
                             const Eigen::VectorXf& weights);

// argmin_{R,t} sum_j w_j ||R x_j + t - y_j||^2 with w normalized as w / (sum w + 1e-5),
// R = V U^T from the SVD of the weighted covariance, V's last column flipped when
// that would be a reflection; t = c_y - R c_x. Solved in double.
// Throws r3pm::Error(kFailedPrecondition) with KabschDegeneracy's reason.
Eigen::Matrix4f WeightedKabsch(const Points& source, const Points& target,
                               const Eigen::VectorXf& weights);

}  // namespace r3pm
