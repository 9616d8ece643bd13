#include "r3pm/synth/sdf_primitives.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"
#include "sdf_checks.h"

namespace r3pm {
namespace {

using sdf_checks::RequirePositive;

void RequireNonEmpty(const Eigen::AlignedBox3d& box, const std::string& what) {
  if (!box.min().allFinite() || !box.max().allFinite() || !(box.sizes().minCoeff() > 0.0))
    throw Error(ErrorCode::kInvalidArgument, what + ": the box must be finite and non-empty");
}

Eigen::Vector3d ToAxisFrame(Axis axis, const Eigen::Vector3d& p) {
  switch (axis) {
    case Axis::kX:
      return {p.y(), p.z(), p.x()};
    case Axis::kY:
      return {p.z(), p.x(), p.y()};
    case Axis::kZ:
      break;
  }
  return p;
}

// Bounds in world coordinates of the axis-frame box [u] x [v] x [w].
Eigen::AlignedBox3d AxisFrameBounds(Axis axis, const Eigen::AlignedBox2d& uv, double lo,
                                    double hi) {
  Eigen::AlignedBox3d box(FromAxisFrame(axis, uv.min().x(), uv.min().y(), lo));
  box.extend(FromAxisFrame(axis, uv.max().x(), uv.max().y(), hi));
  return box;
}

// Exact distance to the intersection of a 2-D region and a slab, given the signed
// distances to each (the standard extrusion combination).
double CombineWithSlab(double in_plane, double axial) {
  const double outside = Eigen::Vector2d(std::max(in_plane, 0.0), std::max(axial, 0.0)).norm();
  return outside + std::min(std::max(in_plane, axial), 0.0);
}

}  // namespace

Eigen::Vector3d FromAxisFrame(Axis axis, double u, double v, double w) {
  switch (axis) {
    case Axis::kX:
      return {w, u, v};
    case Axis::kY:
      return {v, w, u};
    case Axis::kZ:
      break;
  }
  return {u, v, w};
}

Solid Sphere(const Eigen::Vector3d& center, double radius) {
  if (!center.allFinite()) throw Error(ErrorCode::kInvalidArgument, "Sphere: centre not finite");
  RequirePositive(radius, "Sphere radius");
  return {[center, radius](const Eigen::Vector3d& p) { return (p - center).norm() - radius; },
          Eigen::AlignedBox3d(center.array() - radius, center.array() + radius)};
}

Solid Box(const Eigen::AlignedBox3d& box) {
  return RoundedBox(box, 0.0);
}

Solid RoundedBox(const Eigen::AlignedBox3d& box, double radius) {
  RequireNonEmpty(box, "RoundedBox");
  const Eigen::Vector3d half = box.sizes() / 2.0;
  if (!(radius >= 0.0) || radius > half.minCoeff())
    throw Error(ErrorCode::kInvalidArgument, "RoundedBox: radius " + std::to_string(radius) +
                                                 " must lie in [0, half the shortest side]");
  const Eigen::Vector3d center = box.center();
  const Eigen::Vector3d core = half.array() - radius;
  return {[center, core, radius](const Eigen::Vector3d& p) {
            const Eigen::Vector3d q = (p - center).cwiseAbs() - core;
            return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - radius;
          },
          box};
}

Solid ChamferedBox(const Eigen::AlignedBox3d& box, double chamfer) {
  RequireNonEmpty(box, "ChamferedBox");
  const Eigen::Vector3d half = box.sizes() / 2.0;
  if (!(chamfer > 0.0) || chamfer >= half.minCoeff())
    throw Error(ErrorCode::kInvalidArgument, "ChamferedBox: chamfer " + std::to_string(chamfer) +
                                                 " must lie in (0, half the shortest side)");
  const Eigen::Vector3d center = box.center();
  return {[center, half, chamfer](const Eigen::Vector3d& p) {
            const Eigen::Vector3d q = (p - center).cwiseAbs();
            const Eigen::Vector3d d = q - half;
            double result = d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
            // Each bevel plane passes `chamfer` in from the edge on both adjacent faces.
            for (int i = 0; i < 3; ++i) {
              const int j = (i + 1) % 3;
              const double bevel = (q[i] + q[j] - (half[i] + half[j] - chamfer)) / std::sqrt(2.0);
              result = std::max(result, bevel);
            }
            return result;
          },
          box};
}

Solid Extrude(const Profile& profile, Axis axis, double lo, double hi) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi))
    throw Error(ErrorCode::kInvalidArgument, "Extrude: the range [" + std::to_string(lo) + ", " +
                                                 std::to_string(hi) + "] is empty or not finite");
  const double mid = (lo + hi) / 2.0;
  const double half = (hi - lo) / 2.0;
  return {[profile, axis, mid, half](const Eigen::Vector3d& p) {
            const Eigen::Vector3d q = ToAxisFrame(axis, p);
            return CombineWithSlab(profile(q.head<2>()), std::abs(q.z() - mid) - half);
          },
          AxisFrameBounds(axis, profile.bounds, lo, hi)};
}

Solid Cylinder(Axis axis, const Eigen::Vector2d& center, double radius, double lo, double hi) {
  return Extrude(Circle(center, radius), axis, lo, hi);
}

Solid Revolve(const Profile& outline, Axis axis) {
  const double reach =
      std::max(std::abs(outline.bounds.min().x()), std::abs(outline.bounds.max().x()));
  const Eigen::AlignedBox2d disc(Eigen::Vector2d(-reach, -reach), Eigen::Vector2d(reach, reach));
  return {[outline, axis](const Eigen::Vector3d& p) {
            const Eigen::Vector3d q = ToAxisFrame(axis, p);
            return outline(Eigen::Vector2d(q.head<2>().norm(), q.z()));
          },
          AxisFrameBounds(axis, disc, outline.bounds.min().y(), outline.bounds.max().y())};
}

Solid Torus(Axis axis, double major_radius, double minor_radius) {
  RequirePositive(major_radius, "Torus major radius");
  RequirePositive(minor_radius, "Torus minor radius");
  return Revolve(Circle(Eigen::Vector2d(major_radius, 0.0), minor_radius), axis);
}

}  // namespace r3pm
