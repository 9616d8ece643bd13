#pragma once
// Machined features built from the primitives: bolt circles, spur gear outlines,
// shaft keyseats, bevelled shaft ends. Sizes in mm; each function checks that its
// feature fits (holes inside their wedge, teeth above the root) and throws otherwise.

#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_primitives.h"
#include "r3pm/synth/sdf_profile.h"

namespace r3pm {

// `count` round holes of `hole_radius` on a circle of `pitch_radius` around the
// axis, the first at `start_angle` (radians, from +u), through w in [lo, hi].
// Subtract the result from the part.
Solid BoltCircleHoles(Axis axis, int count, double pitch_radius, double hole_radius, double lo,
                      double hi, double start_angle = 0.0);

// Spur gear outline around the origin: `teeth` trapezoidal teeth of the given
// module (pitch diameter = module * teeth, addendum = module, dedendum = 1.25 module).
Profile SpurGearOutline(int teeth, double module);

// A keyseat for a shaft along `axis` of radius `shaft_radius`: a slot of `width`
// cut `depth` deep on the +v side, from w = lo to w = hi, with round ends (as milled
// by an end mill). Subtract the result from the shaft.
Solid Keyseat(Axis axis, double shaft_radius, double width, double depth, double lo, double hi);

// Keeps the solid inside a double cone that bevels the rim of a round part along
// `axis`: a 45-degree chamfer of leg `chamfer` at both end faces w = lo and w = hi
// of a body with outer radius `radius`.
Solid ChamferRoundEnds(const Solid& solid, Axis axis, double radius, double lo, double hi,
                       double chamfer);

}  // namespace r3pm
