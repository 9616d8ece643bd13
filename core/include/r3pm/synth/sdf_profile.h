#pragma once
// Planar profiles as 2-D signed distance functions (negative inside, mm). Profiles
// become solids by extrusion or revolution (sdf_primitives.h). All are exact
// distances except where noted, and all are 1-Lipschitz.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <vector>

namespace r3pm {

using ProfileFunction = std::function<double(const Eigen::Vector2d&)>;

struct Profile {
  ProfileFunction distance;
  Eigen::AlignedBox2d bounds;
  double operator()(const Eigen::Vector2d& p) const { return distance(p); }
};

Profile Circle(const Eigen::Vector2d& center, double radius);
Profile Rectangle(const Eigen::AlignedBox2d& box);
Profile RoundedRectangle(const Eigen::AlignedBox2d& box, double corner_radius);
// A stadium: all points within `radius` of the segment a-b (a milled slot).
Profile Slot(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double radius);
// A simple (non-self-intersecting) polygon in either winding. Throws on fewer than
// three vertices, non-finite coordinates or repeated consecutive vertices.
Profile Polygon(const std::vector<Eigen::Vector2d>& vertices);
// Regular n-gon around the origin; `across_flats` is the distance between opposite
// sides (as a hex key size), one side normal to +x.
Profile RegularPolygon(int sides, double across_flats);
// Outline of a body of revolution in (r, axial) coordinates: `half` runs from a point
// on the axis (r = 0) over the outside (r >= 0) back to the axis. The outline is
// mirrored to r < 0 so that the axis is interior and not a spurious boundary.
Profile RevolutionOutline(const std::vector<Eigen::Vector2d>& half);
// `count` copies of `cell` rotated about the origin by multiples of 2 pi / count. Exact
// when the cell is mirror-symmetric about the +x axis and lies within the wedge
// |angle| <= pi / count (one gear tooth, one bolt hole).
Profile PolarRepeat(const Profile& cell, int count);

Profile Union(const Profile& a, const Profile& b);
Profile Subtract(const Profile& a, const Profile& b);
Profile Translate(const Profile& profile, const Eigen::Vector2d& offset);
// Rotation about the origin, counter-clockwise by `angle` radians.
Profile Rotate(const Profile& profile, double angle);
// Offsets the boundary outward by `amount` (negative: inward); rounds convex corners.
Profile Offset(const Profile& profile, double amount);

}  // namespace r3pm
