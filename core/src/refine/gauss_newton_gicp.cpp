#include "gauss_newton_gicp.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

namespace r3pm {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// The increment exp([omega, v]) applied on the left, as the linearization assumes.
Eigen::Matrix4d Increment(const Vector6d& delta) {
  Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d omega = delta.head<3>();
  const double angle = omega.norm();
  if (angle > 0.0) step.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, omega / angle).matrix();
  step.topRightCorner<3, 1>() = delta.tail<3>();
  return step;
}

// PCL's GICP test: converged when no rotation entry moves by rotation_epsilon and no
// translation entry by transformation_epsilon.
bool Settled(const Eigen::Matrix4d& before, const Eigen::Matrix4d& after,
             const FineSettings& settings) {
  const Eigen::Matrix4d change = (after - before).cwiseAbs();
  return change.topLeftCorner<3, 3>().maxCoeff() < settings.rotation_epsilon &&
         change.topRightCorner<3, 1>().maxCoeff() < settings.transformation_epsilon;
}

// [p]x M, column by column: the cross product of p with each column of M.
Eigen::Matrix3d CrossTimes(const Eigen::Vector3d& p, const Eigen::Matrix3d& m) {
  Eigen::Matrix3d out;
  for (int c = 0; c < 3; ++c) out.col(c) = p.cross(m.col(c));
  return out;
}

}  // namespace

FineResult GaussNewtonGicp(const FineSource& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings) {
  const Points& points = source.points();
  const Covariances& source_cov = *source.covariances();
  const KdTree& tree = target.tree();
  const Points& target_points = tree.points();
  const Covariances& target_cov = target.covariances();
  const float radius = static_cast<float>(settings.max_correspondence_distance);
  // The target's grid answers at its own radius; another radius asks the tree.
  const RadiusGrid* grid = target.grid().radius() == radius ? &target.grid() : nullptr;
  const auto nearest = [&](const Eigen::Vector3f& q) {
    return grid ? grid->NearestWithin(q) : tree.NearestWithin(q, radius);
  };
  // Fewer pairs leave the six unknowns of the step underdetermined.
  constexpr int kMinimumPairs = 6;

  FineResult result;
  Eigen::Matrix4d pose = initial.cast<double>();
  for (int iteration = 0; iteration < settings.max_iterations; ++iteration) {
    const Eigen::Matrix3d rotation = pose.topLeftCorner<3, 3>();
    const Eigen::Vector3d translation = pose.topRightCorner<3, 1>();
    // The cost sum r' M r, M = (C_target + R C_source R')^-1 at this rotation,
    // linearized in [omega, v] with d r / d[omega, v] = [-[p]x, I]:
    // H = sum [[[p]x M [p]x', [p]x M], [M [p]x', M]], g = sum [p x Mr, Mr].
    Eigen::Matrix3d h_rr = Eigen::Matrix3d::Zero(), h_rt = Eigen::Matrix3d::Zero(),
                    h_tt = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g_r = Eigen::Vector3d::Zero(), g_t = Eigen::Vector3d::Zero();
    int pairs = 0;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector3d p = rotation * points.col(i).cast<double>() + translation;
      const Eigen::Index j = nearest(p.cast<float>()).index;
      if (j < 0) continue;
      const Eigen::Matrix3d m =
          (target_cov[static_cast<size_t>(j)] +
           rotation * source_cov[static_cast<size_t>(i)] * rotation.transpose())
              .inverse();
      const Eigen::Vector3d mr = m * (p - target_points.col(j).cast<double>());
      const Eigen::Matrix3d pm = CrossTimes(p, m);  // [p]x M
      h_rr += CrossTimes(p, pm.transpose());        // [p]x M [p]x'
      h_rt += pm;
      h_tt += m;
      g_r += p.cross(mr);
      g_t += mr;
      ++pairs;
    }
    result.iterations = iteration + 1;
    if (pairs < kMinimumPairs) break;
    Matrix6d hessian;
    hessian.topLeftCorner<3, 3>() = h_rr;
    hessian.topRightCorner<3, 3>() = h_rt;
    hessian.bottomLeftCorner<3, 3>() = h_rt.transpose();
    hessian.bottomRightCorner<3, 3>() = h_tt;
    Vector6d gradient;
    gradient.head<3>() = g_r;
    gradient.tail<3>() = g_t;
    const Vector6d delta = hessian.ldlt().solve(-gradient);
    if (!delta.allFinite()) break;
    const Eigen::Matrix4d next = Increment(delta) * pose;
    const bool settled = Settled(pose, next, settings);
    pose = next;
    if (settled) {
      result.converged = iteration + 1 < settings.max_iterations;
      break;
    }
  }
  result.transform = pose.cast<float>();
  if (!result.transform.allFinite()) {
    result.transform = initial;
    result.converged = false;
  }

  // PCL's fitness score at the final pose, as RefineAlignment reports it for every method.
  const Eigen::Matrix3f rotation = result.transform.topLeftCorner<3, 3>();
  const Eigen::Vector3f translation = result.transform.topRightCorner<3, 1>();
  double sum = 0.0;
  int within = 0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Neighbor n = nearest(rotation * points.col(i) + translation);
    if (n.index < 0) continue;
    sum += n.squared_distance;
    ++within;
  }
  result.mean_squared_error = within > 0 ? sum / within : std::numeric_limits<double>::infinity();
  return result;
}

}  // namespace r3pm
