#pragma once
// Solids as signed distance functions: negative inside, positive outside, in mm.
// Every function built here is Lipschitz with constant <= kSdfLipschitzBound, so
// |f(p)| / kSdfLipschitzBound never overestimates the distance from p to the surface;
// the mesher relies on that to skip grid blocks far from the surface.
// Booleans follow the usual rules: union = min, intersection = max,
// difference = max(a, -b) (exact outside, a lower bound inside).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <vector>

namespace r3pm {

// The chamfer union's bevel plane (a + b) / sqrt(2) is the one operation steeper than 1.
inline constexpr double kSdfLipschitzBound = 1.4142135623730951;

using SdfFunction = std::function<double(const Eigen::Vector3d&)>;

// A solid and a box that contains it (grids are laid over the box).
struct Solid {
  SdfFunction distance;
  Eigen::AlignedBox3d bounds;
  double operator()(const Eigen::Vector3d& p) const { return distance(p); }
};

Solid Union(const Solid& a, const Solid& b);
Solid Union(const std::vector<Solid>& solids);  // throws on an empty list
Solid Intersect(const Solid& a, const Solid& b);
Solid Subtract(const Solid& a, const Solid& b);  // a without b
// Union with a concave fillet of about `radius` where a and b meet (polynomial
// smooth minimum; its gradient is a convex mix of both, so it stays 1-Lipschitz).
Solid FilletUnion(const Solid& a, const Solid& b, double radius);
// Union with a 45-degree chamfer of leg `size` in the concave corner where a and b meet.
Solid ChamferUnion(const Solid& a, const Solid& b, double size);

Solid Translate(const Solid& solid, const Eigen::Vector3d& offset);
// Rigid motion x -> pose * x of the solid (rigid, so distances are kept).
Solid Transform(const Solid& solid, const Eigen::Isometry3d& pose);

}  // namespace r3pm
