#include "r3pm/net/kabsch.h"

#include <Eigen/SVD>

#include "r3pm/common/error.h"
#include "r3pm/net/matching.h"

namespace r3pm {

std::string KabschDegeneracy(const Points& source, const Points& target,
                             const Eigen::VectorXf& weights) {
  if (source.cols() != target.cols() || source.cols() != weights.size())
    return "sizes differ: " + std::to_string(source.cols()) + " source points, " +
           std::to_string(target.cols()) + " targets, " + std::to_string(weights.size()) +
           " weights";
  if (!weights.allFinite()) return "match weights are not finite";
  if (!source.allFinite() || !target.allFinite()) return "points are not finite";
  if (weights.size() > 0 && weights.minCoeff() < 0.0f) return "a match weight is negative";
  const double total = weights.cast<double>().sum();
  if (total < kMinKabschTotalWeight)
    return "total match weight " + std::to_string(total) + " is below " +
           std::to_string(kMinKabschTotalWeight) + " (nothing matched)";
  const auto matched =
      (weights.array().cast<double>() > kMinKabschPointWeightFraction * total).count();
  if (matched < 3)
    return "only " + std::to_string(matched) + " points carry match weight (3 are needed)";
  return "";
}

Eigen::Matrix4f WeightedKabsch(const Points& source, const Points& target,
                               const Eigen::VectorXf& weights) {
  if (const std::string why = KabschDegeneracy(source, target, weights); !why.empty())
    throw Error(ErrorCode::kFailedPrecondition, "weighted Kabsch: " + why);
  const Eigen::Matrix3Xd x = source.cast<double>(), y = target.cast<double>();
  const Eigen::VectorXd w = weights.cast<double>() / (weights.cast<double>().sum() + kMatchEpsilon);
  const Eigen::Vector3d cx = x * w, cy = y * w;
  // Covariance sum_j w_j (x_j - c_x)(y_j - c_y)^T; its SVD U S V^T gives R = V U^T.
  const Eigen::Matrix3d cov = (x.colwise() - cx) * w.asDiagonal() * (y.colwise() - cy).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d v = svd.matrixV();
  Eigen::Matrix3d rotation = v * svd.matrixU().transpose();
  if (rotation.determinant() < 0.0) {  // a reflection fits better: take the nearest rotation
    v.col(2) *= -1.0;
    rotation = v * svd.matrixU().transpose();
  }
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  transform.topLeftCorner<3, 3>() = rotation;
  transform.topRightCorner<3, 1>() = cy - rotation * cx;
  return transform.cast<float>();
}

}  // namespace r3pm
