#include "r3pm/synth/sdf_features.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "sdf_checks.h"

namespace r3pm {
namespace {

using sdf_checks::RequirePositive;

Eigen::Vector2d Polar(double radius, double angle) {
  return {radius * std::cos(angle), radius * std::sin(angle)};
}

// The axis whose (u, v) plane contains the shaft axis w and the shaft's u direction,
// i.e. the one that points along the shaft's v; its profile coordinates are (w, u).
Axis AxisAlongV(Axis shaft) {
  switch (shaft) {
    case Axis::kX:
      return Axis::kZ;
    case Axis::kY:
      return Axis::kX;
    case Axis::kZ:
      break;
  }
  return Axis::kY;
}

}  // namespace

Solid BoltCircleHoles(Axis axis, int count, double pitch_radius, double hole_radius, double lo,
                      double hi, double start_angle) {
  RequirePositive(pitch_radius, "BoltCircleHoles pitch radius");
  RequirePositive(hole_radius, "BoltCircleHoles hole radius");
  if (count < 1 || count > 360)
    throw Error(ErrorCode::kInvalidArgument,
                "BoltCircleHoles: count must lie in [1, 360], got " + std::to_string(count));
  // PolarRepeat is exact only while each hole stays inside its own wedge.
  if (count > 1 && hole_radius >= pitch_radius * std::sin(std::numbers::pi / count))
    throw Error(ErrorCode::kInvalidArgument, "BoltCircleHoles: " + std::to_string(count) +
                                                 " holes of radius " + std::to_string(hole_radius) +
                                                 " overlap on pitch radius " +
                                                 std::to_string(pitch_radius));
  const Profile holes = Rotate(
      PolarRepeat(Circle(Eigen::Vector2d(pitch_radius, 0.0), hole_radius), count), start_angle);
  return Extrude(holes, axis, lo, hi);
}

Profile SpurGearOutline(int teeth, double module) {
  if (teeth < 6 || teeth > 300)
    throw Error(ErrorCode::kInvalidArgument,
                "SpurGearOutline: teeth must lie in [6, 300], got " + std::to_string(teeth));
  RequirePositive(module, "SpurGearOutline module");
  const double pitch = module * teeth / 2.0;
  const double tip = pitch + module;
  const double root = pitch - 1.25 * module;
  // Half the tooth's angular width: at the pitch circle a tooth is half a pitch wide;
  // a trapezoid wider at the root and narrower at the tip stands in for the involute.
  const double half_pitch_angle = std::numbers::pi / (2.0 * teeth);
  const double at_tip = 0.6 * half_pitch_angle;
  const double at_root = 1.3 * half_pitch_angle;
  const double foot = root - 0.5 * module;  // sunk into the root disc so the two overlap
  const Profile tooth = Polygon(
      {Polar(foot, -at_root), Polar(tip, -at_tip), Polar(tip, at_tip), Polar(foot, at_root)});
  return Union(Circle(Eigen::Vector2d::Zero(), root), PolarRepeat(tooth, teeth));
}

Solid Keyseat(Axis axis, double shaft_radius, double width, double depth, double lo, double hi) {
  RequirePositive(shaft_radius, "Keyseat shaft radius");
  RequirePositive(width, "Keyseat width");
  RequirePositive(depth, "Keyseat depth");
  if (depth >= shaft_radius || width >= 2.0 * shaft_radius || !(hi - lo >= width))
    throw Error(ErrorCode::kInvalidArgument,
                "Keyseat: width " + std::to_string(width) + " x depth " + std::to_string(depth) +
                    " over length " + std::to_string(hi - lo) + " does not fit a shaft of radius " +
                    std::to_string(shaft_radius));
  const double r = width / 2.0;
  const Profile slot = Slot(Eigen::Vector2d(lo + r, 0.0), Eigen::Vector2d(hi - r, 0.0), r);
  return Extrude(slot, AxisAlongV(axis), shaft_radius - depth, shaft_radius + width);
}

Solid ChamferRoundEnds(const Solid& solid, Axis axis, double radius, double lo, double hi,
                       double chamfer) {
  RequirePositive(radius, "ChamferRoundEnds radius");
  RequirePositive(chamfer, "ChamferRoundEnds chamfer");
  if (chamfer >= radius || 2.0 * chamfer >= hi - lo)
    throw Error(ErrorCode::kInvalidArgument, "ChamferRoundEnds: chamfer " +
                                                 std::to_string(chamfer) +
                                                 " too large for radius " + std::to_string(radius));
  const Solid cone{[axis, radius, lo, hi, chamfer](const Eigen::Vector3d& p) {
                     const double w = axis == Axis::kX ? p.x() : axis == Axis::kY ? p.y() : p.z();
                     const double rho = std::sqrt(std::max(p.squaredNorm() - w * w, 0.0));
                     const double beyond_end = std::max(w - hi, lo - w);
                     return (rho + beyond_end - (radius - chamfer)) / std::sqrt(2.0);
                   },
                   solid.bounds};
  return Intersect(solid, cone);
}

}  // namespace r3pm
