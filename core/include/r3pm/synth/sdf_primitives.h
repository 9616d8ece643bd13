#pragma once
// Solid primitives: boxes (sharp, rounded, chamfered), spheres, extrusions and
// bodies of revolution of planar profiles (cylinders, prisms, slots, stepped shafts).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_profile.h"

namespace r3pm {

// A profile's (u, v) plane for each extrusion / revolution axis, right-handed:
// kX: (u, v, w) = (y, z, x); kY: (z, x, y); kZ: (x, y, z).
enum class Axis { kX, kY, kZ };

// Lifts in-plane coordinates (u, v) and the axial coordinate w back to (x, y, z).
Eigen::Vector3d FromAxisFrame(Axis axis, double u, double v, double w);

Solid Sphere(const Eigen::Vector3d& center, double radius);
Solid Box(const Eigen::AlignedBox3d& box);
// All twelve edges rounded with `radius` (exact distance).
Solid RoundedBox(const Eigen::AlignedBox3d& box, double radius);
// All twelve edges cut by 45-degree chamfers with leg `chamfer`.
Solid ChamferedBox(const Eigen::AlignedBox3d& box, double chamfer);

// The profile swept along `axis` from w = lo to w = hi (exact distance).
Solid Extrude(const Profile& profile, Axis axis, double lo, double hi);
// A round bar along `axis` whose centre line passes through (u, v) = center.
Solid Cylinder(Axis axis, const Eigen::Vector2d& center, double radius, double lo, double hi);
// The profile, given in (r, w) coordinates, revolved about `axis` through the origin.
// Use RevolutionOutline for outlines that touch the axis.
Solid Revolve(const Profile& outline, Axis axis);
Solid Torus(Axis axis, double major_radius, double minor_radius);

}  // namespace r3pm
