#include "r3pm/metrics/metrics.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

void CheckCloud(const Points& points, const char* name) {
  if (points.cols() == 0)
    throw Error(ErrorCode::kInvalidArgument,
                std::string("EvaluateAlignment: ") + name + " is empty");
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      throw Error(ErrorCode::kInvalidArgument, std::string("EvaluateAlignment: ") + name +
                                                   " point " + std::to_string(i) +
                                                   " has a non-finite coordinate");
}

// mean over the queries of the distance (not squared) to their nearest neighbour.
double MeanDistance(const std::vector<Neighbor>& neighbors) {
  double sum = 0.0;
  for (const Neighbor& n : neighbors) sum += std::sqrt(static_cast<double>(n.squared_distance));
  return sum / static_cast<double>(neighbors.size());
}

}  // namespace

AlignmentQuality EvaluateAlignment(const Points& aligned_source, const Points& target,
                                   const KdTree& target_tree, double tau, int threads,
                                   const Points* chamfer_target) {
  if (!(tau > 0.0) || !std::isfinite(tau))
    throw Error(ErrorCode::kInvalidArgument,
                "EvaluateAlignment: tau must be positive and finite, got " + std::to_string(tau));
  CheckCloud(aligned_source, "aligned source");
  CheckCloud(target, "target");
  if (target_tree.size() != target.cols())
    throw Error(ErrorCode::kInvalidArgument,
                "EvaluateAlignment: target_tree holds " + std::to_string(target_tree.size()) +
                    " points but the target has " + std::to_string(target.cols()) +
                    "; the tree must be built on the target");

  // Sums run sequentially over the per-query results, so the figures do not
  // depend on the thread count.
  const std::vector<Neighbor> to_target = target_tree.NearestAll(aligned_source, threads);
  AlignmentQuality quality;
  quality.tau = tau;
  double inlier_squared_sum = 0.0;
  for (const Neighbor& n : to_target) {
    const double squared = static_cast<double>(n.squared_distance);
    if (std::sqrt(squared) < tau) {  // strict, as Open3D's evaluate_registration
      ++quality.inliers;
      inlier_squared_sum += squared;
    }
  }
  quality.fitness =
      static_cast<double>(quality.inliers) / static_cast<double>(aligned_source.cols());
  if (quality.inliers > 0)
    quality.inlier_rmse = std::sqrt(inlier_squared_sum / static_cast<double>(quality.inliers));

  const Points& reverse = chamfer_target != nullptr ? *chamfer_target : target;
  CheckCloud(reverse, "chamfer target");
  const KdTree source_tree(aligned_source);
  quality.chamfer =
      MeanDistance(to_target) + MeanDistance(source_tree.NearestAll(reverse, threads));
  return quality;
}

double RotationErrorDeg(const Eigen::Matrix3d& r_gt, const Eigen::Matrix3d& r_est) {
  if (!r_gt.allFinite() || !r_est.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "RotationErrorDeg: rotation matrix has a non-finite entry");
  // Rounding can push the cosine just past +-1, where arccos is NaN.
  const double cosine = std::clamp(((r_gt * r_est.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(cosine) * 180.0 / 3.14159265358979323846;
}

double TranslationError(const Eigen::Vector3d& t_gt, const Eigen::Vector3d& t_est) {
  if (!t_gt.allFinite() || !t_est.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "TranslationError: translation has a non-finite entry");
  return (t_gt - t_est).norm();
}

}  // namespace r3pm
