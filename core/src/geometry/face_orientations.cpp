#include "r3pm/geometry/face_orientations.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/neighbourhood.h"

namespace r3pm {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument, "face orientations: " + what);
}

double Radians(double deg) {
  return deg * std::numbers::pi / 180.0;
}

void Check(const FaceDirectionOptions& o) {
  if (o.neighbours < 4 || o.neighbours > 256)
    Fail("neighbours must be in [4, 256], got " + std::to_string(o.neighbours));
  if (!(o.max_surface_variation > 0 && o.max_surface_variation <= 1.0 / 3.0))
    Fail("max_surface_variation must be in (0, 1/3], got " +
         std::to_string(o.max_surface_variation));
  if (!(o.cluster_deg > 0 && o.cluster_deg <= 45))
    Fail("cluster_deg must be in (0, 45], got " + std::to_string(o.cluster_deg));
  if (o.max_directions < 1)
    Fail("max_directions must be >= 1, got " + std::to_string(o.max_directions));
  if (!(o.min_share >= 0 && o.min_share <= 1))
    Fail("min_share must be in [0, 1], got " + std::to_string(o.min_share));
  if (o.max_cluster_normals < 1) Fail("max_cluster_normals must be >= 1");
}

void Check(const FaceOrientationOptions& o, const std::vector<FaceDirection>& source,
           const std::vector<FaceDirection>& target) {
  if (!(o.angle_tolerance_deg > 0 && o.angle_tolerance_deg <= 45))
    Fail("angle_tolerance_deg must be in (0, 45], got " + std::to_string(o.angle_tolerance_deg));
  if (!(o.min_pair_angle_deg > 0 && o.min_pair_angle_deg < 90))
    Fail("min_pair_angle_deg must be in (0, 90), got " + std::to_string(o.min_pair_angle_deg));
  if (o.axis_steps < 1 || o.axis_steps > 360)
    Fail("axis_steps must be in [1, 360], got " + std::to_string(o.axis_steps));
  if (!(o.distinct_deg >= 0 && o.distinct_deg <= 180))
    Fail("distinct_deg must be in [0, 180], got " + std::to_string(o.distinct_deg));
  if (o.max_hypotheses < 1)
    Fail("max_hypotheses must be >= 1, got " + std::to_string(o.max_hypotheses));
  for (const auto* side : {&source, &target})
    for (const FaceDirection& d : *side)
      if (!d.direction.allFinite() || std::abs(d.direction.norm() - 1.0f) > 1e-3f)
        Fail("a direction is not a unit vector");
}

// Normals of the points that lie on a plane face (their neighbourhood is flat
// and spans a patch, not a line: a line of a sparse scan has no normal).
std::vector<Eigen::Vector3f> PlaneNormals(const Points& points, int neighbours,
                                          double max_variation) {
  constexpr float kMinPatchSpread = 0.01f;  // middle over largest eigenvalue
  const KdTree tree(points);
  std::vector<Eigen::Vector3f> normals;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eigen(
        NeighbourhoodScatter(points, tree.KNearest(points.col(i), neighbours)));
    const Eigen::Vector3f lambda = eigen.eigenvalues();  // ascending
    if (!(lambda(2) > 0)) continue;
    if (lambda(0) <= static_cast<float>(max_variation) * lambda.sum() &&
        lambda(1) >= kMinPatchSpread * lambda(2))
      normals.push_back(eigen.eigenvectors().col(0));
  }
  return normals;
}

// Greedy: the normal with most unclaimed normals near it (as lines) seeds a
// direction, refined to their principal direction, which claims its own.
// Shares are of `total` points.
std::vector<FaceDirection> ClusterNormals(const std::vector<Eigen::Vector3f>& all,
                                          Eigen::Index total, const FaceDirectionOptions& options) {
  if (all.empty()) return {};
  // Evenly strided (the clustering is quadratic); each kept normal stands for `weight` points.
  const size_t stride = (all.size() + static_cast<size_t>(options.max_cluster_normals) - 1) /
                        static_cast<size_t>(options.max_cluster_normals);
  std::vector<Eigen::Vector3f> normals;
  for (size_t i = 0; i < all.size(); i += stride) normals.push_back(all[i]);
  const double weight = static_cast<double>(all.size()) / static_cast<double>(normals.size()) /
                        static_cast<double>(total);
  const auto cos_in = static_cast<float>(std::cos(Radians(options.cluster_deg)));
  const size_t n = normals.size();
  std::vector<int> near(n, 0);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) near[i] += std::abs(normals[i].dot(normals[j])) > cos_in;
  std::vector<char> claimed(n, 0);
  std::vector<FaceDirection> out;
  while (static_cast<int>(out.size()) < options.max_directions) {
    size_t seed = n;
    for (size_t i = 0; i < n; ++i)
      if (!claimed[i] && (seed == n || near[i] > near[seed])) seed = i;
    if (seed == n || near[seed] < 3) break;
    Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
    for (size_t j = 0; j < n; ++j)
      if (!claimed[j] && std::abs(normals[seed].dot(normals[j])) > cos_in)
        scatter += normals[j] * normals[j].transpose();
    const Eigen::Vector3f direction =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(scatter).eigenvectors().col(2);
    int members = 0;
    for (size_t j = 0; j < n; ++j) {
      if (claimed[j] || std::abs(direction.dot(normals[j])) <= cos_in) continue;
      claimed[j] = 1;
      ++members;
      for (size_t k = 0; k < n; ++k) near[k] -= std::abs(normals[j].dot(normals[k])) > cos_in;
    }
    const double share = members * weight;
    if (share < options.min_share || members < 3) break;
    out.push_back({direction.normalized(), share});
  }
  return out;
}

// The rotation taking u1, u2 (and their cross product) onto v1, v2 (and theirs),
// least squares when the angles differ a little.
Eigen::Matrix3f AlignPair(const Eigen::Vector3f& u1, const Eigen::Vector3f& u2,
                          const Eigen::Vector3f& v1, const Eigen::Vector3f& v2) {
  const Eigen::Matrix3f h = u1 * v1.transpose() + u2 * v2.transpose() +
                            u1.cross(u2).normalized() * v1.cross(v2).normalized().transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3f> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3f d = Eigen::Matrix3f::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0f : 1.0f;
  return svd.matrixV() * d * svd.matrixU().transpose();
}

// Any unit vector perpendicular to `v`.
Eigen::Vector3f Perpendicular(const Eigen::Vector3f& v) {
  return v.cross(std::abs(v.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY())
      .normalized();
}

// Angle between two directions taken as lines, in [0, pi/2].
double LineAngle(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::min(1.0, std::abs(static_cast<double>(a.dot(b)))));
}

struct Candidate {
  double plausibility;  // product of the paired directions' shares
  Eigen::Matrix3f rotation;
};

}  // namespace

std::vector<FaceDirection> DominantFaceDirections(const Points& points,
                                                  const FaceDirectionOptions& options) {
  Check(options);
  if (!points.allFinite()) Fail("a point has a non-finite coordinate");
  if (points.cols() < options.neighbours) return {};
  return ClusterNormals(PlaneNormals(points, options.neighbours, options.max_surface_variation),
                        points.cols(), options);
}

std::vector<FaceDirection> DominantFaceDirectionsOfNormals(const Normals& normals,
                                                           const FaceDirectionOptions& options) {
  Check(options);
  std::vector<Eigen::Vector3f> all;
  for (Eigen::Index i = 0; i < normals.cols(); ++i) {
    if (!normals.col(i).allFinite() || std::abs(normals.col(i).norm() - 1.0f) > 1e-3f)
      Fail("normal " + std::to_string(i) + " is not a unit vector");
    all.push_back(normals.col(i));
  }
  return ClusterNormals(all, normals.cols(), options);
}

std::vector<Eigen::Matrix3f> FaceOrientationHypotheses(const std::vector<FaceDirection>& source,
                                                       const std::vector<FaceDirection>& target,
                                                       const FaceOrientationOptions& options) {
  Check(options, source, target);
  const double tolerance = Radians(options.angle_tolerance_deg);
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < source.size(); ++i)
    for (size_t j = i + 1; j < source.size(); ++j) {
      const Eigen::Vector3f& u1 = source[i].direction;
      const Eigen::Vector3f& u2 = source[j].direction;
      if (LineAngle(u1, u2) < Radians(options.min_pair_angle_deg)) continue;
      const double source_angle = std::acos(std::clamp(static_cast<double>(u1.dot(u2)), -1.0, 1.0));
      for (size_t a = 0; a < target.size(); ++a)
        for (size_t b = 0; b < target.size(); ++b) {
          if (a == b) continue;
          // Directions are lines: each sign pairing whose oriented angle matches.
          for (const float s1 : {1.0f, -1.0f})
            for (const float s2 : {1.0f, -1.0f}) {
              const Eigen::Vector3f v1 = s1 * target[a].direction;
              const Eigen::Vector3f v2 = s2 * target[b].direction;
              const double angle =
                  std::acos(std::clamp(static_cast<double>(v1.dot(v2)), -1.0, 1.0));
              if (std::abs(angle - source_angle) > tolerance) continue;
              candidates.push_back(
                  {source[i].share * source[j].share * target[a].share * target[b].share,
                   AlignPair(u1, u2, v1, v2)});
            }
        }
    }
  if (candidates.empty()) {
    // One direction fixes the rotation up to a turn about it: sample the turns.
    for (const FaceDirection& s : source)
      for (const FaceDirection& t : target)
        for (const float sign : {1.0f, -1.0f}) {
          const Eigen::Vector3f axis = sign * t.direction;
          const Eigen::Matrix3f base =
              AlignPair(s.direction, Perpendicular(s.direction), axis, Perpendicular(axis));
          for (int k = 0; k < options.axis_steps; ++k) {
            const auto turn = static_cast<float>(2.0 * std::numbers::pi * k / options.axis_steps);
            candidates.push_back(
                {s.share * t.share, Eigen::AngleAxisf(turn, axis).toRotationMatrix() * base});
          }
        }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& x, const Candidate& y) { return x.plausibility > y.plausibility; });
  const auto distinct = static_cast<float>(Radians(options.distinct_deg));
  std::vector<Eigen::Matrix3f> out;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(out.size()) >= options.max_hypotheses) break;
    const bool repeated = std::any_of(out.begin(), out.end(), [&](const Eigen::Matrix3f& r) {
      return Eigen::AngleAxisf(r.transpose() * c.rotation).angle() < distinct;
    });
    if (!repeated) out.push_back(c.rotation);
  }
  return out;
}

}  // namespace r3pm
