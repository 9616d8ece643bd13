#include "r3pm/synth/sdf_profile.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "r3pm/common/error.h"
#include "sdf_checks.h"

namespace r3pm {
namespace {

using sdf_checks::RequirePositive;

void RequireFinite(const Eigen::Vector2d& p, const std::string& what) {
  if (!p.allFinite())
    throw Error(ErrorCode::kInvalidArgument, what + " has a non-finite coordinate");
}

Eigen::AlignedBox2d Grown(Eigen::AlignedBox2d box, double margin) {
  box.min().array() -= margin;
  box.max().array() += margin;
  return box;
}

// Distance from p to a box centred at the origin with half extents `half` (exact).
double CenteredBoxDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& half) {
  const Eigen::Vector2d q = p.cwiseAbs() - half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

}  // namespace

Profile Circle(const Eigen::Vector2d& center, double radius) {
  RequireFinite(center, "Circle centre");
  RequirePositive(radius, "Circle radius");
  return {[center, radius](const Eigen::Vector2d& p) { return (p - center).norm() - radius; },
          Eigen::AlignedBox2d(center.array() - radius, center.array() + radius)};
}

Profile Rectangle(const Eigen::AlignedBox2d& box) {
  return RoundedRectangle(box, 0.0);
}

Profile RoundedRectangle(const Eigen::AlignedBox2d& box, double corner_radius) {
  const Eigen::Vector2d half = box.sizes() / 2.0;
  if (!box.min().allFinite() || !box.max().allFinite() || !(half.minCoeff() > 0.0))
    throw Error(ErrorCode::kInvalidArgument, "Rectangle: the box must be finite and non-empty");
  if (!(corner_radius >= 0.0) || corner_radius > half.minCoeff())
    throw Error(ErrorCode::kInvalidArgument, "RoundedRectangle: corner radius " +
                                                 std::to_string(corner_radius) +
                                                 " must lie in [0, half the shorter side]");
  const Eigen::Vector2d center = box.center();
  const Eigen::Vector2d core = half.array() - corner_radius;
  return {[center, core, corner_radius](const Eigen::Vector2d& p) {
            return CenteredBoxDistance(p - center, core) - corner_radius;
          },
          box};
}

Profile Slot(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double radius) {
  RequireFinite(a, "Slot end");
  RequireFinite(b, "Slot end");
  RequirePositive(radius, "Slot radius");
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  Eigen::AlignedBox2d bounds(a);
  bounds.extend(b);
  return {[a, ab, length2, radius](const Eigen::Vector2d& p) {
            const double t = length2 > 0.0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
            return (p - a - t * ab).norm() - radius;
          },
          Grown(bounds, radius)};
}

Profile Polygon(const std::vector<Eigen::Vector2d>& vertices) {
  if (vertices.size() < 3)
    throw Error(ErrorCode::kInvalidArgument,
                "Polygon: needs at least 3 vertices, got " + std::to_string(vertices.size()));
  Eigen::AlignedBox2d bounds;
  for (size_t i = 0; i < vertices.size(); ++i) {
    RequireFinite(vertices[i], "Polygon vertex " + std::to_string(i));
    if (vertices[i] == vertices[(i + 1) % vertices.size()])
      throw Error(ErrorCode::kInvalidArgument,
                  "Polygon: vertex " + std::to_string(i) + " repeats the next one");
    bounds.extend(vertices[i]);
  }
  // Nearest edge gives the distance; the crossing parity of a horizontal ray gives
  // the sign (after Quilez, "2D distance functions").
  return {[vertices](const Eigen::Vector2d& p) {
            double d2 = (p - vertices[0]).squaredNorm();
            double sign = 1.0;
            for (size_t i = 0, j = vertices.size() - 1; i < vertices.size(); j = i++) {
              const Eigen::Vector2d e = vertices[j] - vertices[i];
              const Eigen::Vector2d w = p - vertices[i];
              const Eigen::Vector2d b = w - e * std::clamp(w.dot(e) / e.squaredNorm(), 0.0, 1.0);
              d2 = std::min(d2, b.squaredNorm());
              const bool c1 = p.y() >= vertices[i].y();
              const bool c2 = p.y() < vertices[j].y();
              const bool c3 = e.x() * w.y() > e.y() * w.x();
              if ((c1 && c2 && c3) || (!c1 && !c2 && !c3)) sign = -sign;
            }
            return sign * std::sqrt(d2);
          },
          bounds};
}

Profile RegularPolygon(int sides, double across_flats) {
  if (sides < 3 || sides > 64)
    throw Error(ErrorCode::kInvalidArgument,
                "RegularPolygon: sides must lie in [3, 64], got " + std::to_string(sides));
  RequirePositive(across_flats, "RegularPolygon across-flats size");
  const double circumradius = across_flats / 2.0 / std::cos(std::numbers::pi / sides);
  std::vector<Eigen::Vector2d> vertices;
  for (int i = 0; i < sides; ++i) {
    const double angle = std::numbers::pi * (2.0 * i + 1.0) / sides;
    vertices.emplace_back(circumradius * std::cos(angle), circumradius * std::sin(angle));
  }
  return Polygon(vertices);
}

Profile RevolutionOutline(const std::vector<Eigen::Vector2d>& half) {
  if (half.size() < 3)
    throw Error(ErrorCode::kInvalidArgument,
                "RevolutionOutline: needs at least 3 points, got " + std::to_string(half.size()));
  if (half.front().x() != 0.0 || half.back().x() != 0.0)
    throw Error(ErrorCode::kInvalidArgument,
                "RevolutionOutline: the outline must start and end on the axis (r = 0)");
  std::vector<Eigen::Vector2d> full = half;
  for (size_t i = half.size() - 2; i >= 1; --i) {
    if (!(half[i].x() > 0.0))
      throw Error(ErrorCode::kInvalidArgument,
                  "RevolutionOutline: point " + std::to_string(i) + " must have r > 0");
    full.emplace_back(-half[i].x(), half[i].y());
  }
  return Polygon(full);
}

Profile PolarRepeat(const Profile& cell, int count) {
  if (count < 1 || count > 1000)
    throw Error(ErrorCode::kInvalidArgument,
                "PolarRepeat: count must lie in [1, 1000], got " + std::to_string(count));
  const double sector = 2.0 * std::numbers::pi / count;
  double reach = 0.0;
  for (int corner = 0; corner < 4; ++corner)
    reach = std::max(
        reach, cell.bounds.corner(static_cast<Eigen::AlignedBox2d::CornerType>(corner)).norm());
  return {[cell, sector](const Eigen::Vector2d& p) {
            // Rotate p into the wedge around +x that holds the cell.
            const double angle = std::atan2(p.y(), p.x());
            const double local = angle - sector * std::round(angle / sector);
            const double r = p.norm();
            return cell(Eigen::Vector2d(r * std::cos(local), r * std::sin(local)));
          },
          Eigen::AlignedBox2d(Eigen::Vector2d(-reach, -reach), Eigen::Vector2d(reach, reach))};
}

Profile Union(const Profile& a, const Profile& b) {
  return {[a, b](const Eigen::Vector2d& p) { return std::min(a(p), b(p)); },
          a.bounds.merged(b.bounds)};
}

Profile Subtract(const Profile& a, const Profile& b) {
  return {[a, b](const Eigen::Vector2d& p) { return std::max(a(p), -b(p)); }, a.bounds};
}

Profile Translate(const Profile& profile, const Eigen::Vector2d& offset) {
  RequireFinite(offset, "Translate offset");
  return {[profile, offset](const Eigen::Vector2d& p) { return profile(p - offset); },
          Eigen::AlignedBox2d(profile.bounds.min() + offset, profile.bounds.max() + offset)};
}

Profile Rotate(const Profile& profile, double angle) {
  if (!std::isfinite(angle)) throw Error(ErrorCode::kInvalidArgument, "Rotate: angle not finite");
  const Eigen::Rotation2Dd rotation(angle);
  const Eigen::Matrix2d inverse = rotation.inverse().toRotationMatrix();
  Eigen::AlignedBox2d bounds;
  for (int corner = 0; corner < 4; ++corner)
    bounds.extend(rotation *
                  profile.bounds.corner(static_cast<Eigen::AlignedBox2d::CornerType>(corner)));
  return {[profile, inverse](const Eigen::Vector2d& p) { return profile(inverse * p); }, bounds};
}

Profile Offset(const Profile& profile, double amount) {
  if (!std::isfinite(amount))
    throw Error(ErrorCode::kInvalidArgument, "Offset: amount must be finite");
  return {[profile, amount](const Eigen::Vector2d& p) { return profile(p) - amount; },
          Grown(profile.bounds, std::max(amount, 0.0))};
}

}  // namespace r3pm
