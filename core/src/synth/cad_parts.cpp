#include "r3pm/synth/cad_parts.h"

#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/synth/marching_simplify.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_features.h"
#include "r3pm/synth/sdf_primitives.h"
#include "r3pm/synth/sdf_profile.h"

// Dimensions (mm). The Cranfield benchmark parts follow Collins, Palmer & Rathmill
// (1985) as closely as we recall them; they are approximations, not the drawings.
// Clearance holes are 0.2 mm over their pegs, as in the benchmark's loose fits.
//
// | part          | envelope (x y z)  | features                                               |
// |---------------|-------------------|--------------------------------------------------------|
// | base_plate    | 160 x 100 x 10    | row on y = 0: square pockets 10.2 sq. x 6 deep at     |
// |               |                   | x = +-60, round holes d10.2 at x = +-30, shaft hole     |
// |               |                   | d12.2 at x = 0 (through); square through-holes 10.2   |
// |               |                   | sq. at (+-60, +-35); 1 mm edge chamfer                 |
// | pendulum      | 126 x 32 x 8      | head d32 with shaft bore d12.2 at x = 0; arm 20 wide  |
// |               |                   | to a d20 round end with a d6 hole at x = 100; r4      |
// |               |                   | fillet head-arm                                        |
// | separator     | 100 x 30 x 20     | plate 100 x 30 x 8; peg holes d10.2 at x = +-40;      |
// |               |                   | spacer boss d22 x 12 on top around the d12.2 bore;    |
// |               |                   | 1.5 mm chamfer at the boss foot                        |
// | round_peg     | d14 x 40          | body d10 x 36 with 1 mm lead chamfer, collar d14 x 4, |
// |               |                   | collar edge 0.5 mm chamfer                             |
// | square_peg    | 10 x 10 x 40      | square 10 x 10 x 32 with 0.8 mm edge chamfers, round  |
// |               |                   | neck d8 x 8 on top                                     |
// | shaft         | d12 x 120         | 1 mm x 45 deg chamfer at both ends                    |
// | angle_bracket | 60 x 40 x 50      | L of 6 mm plate: foot 60 x 40, web 40 x 50; r4 inner  |
// |               |                   | fillet; two d6.6 holes in each flange, 24 mm apart    |
// | flange        | d100 x 32         | disc d100 x 12 with 1.5 mm rim chamfer, hub d50 x 20, |
// |               |                   | bore d25, six d9 holes on PCD 75, r3 hub-foot bevel    |

namespace r3pm {
namespace {

using Eigen::AlignedBox2d;
using Eigen::AlignedBox3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

// Edge collapse may move the surface by this fraction of a grid cell: flat faces and
// cylinders lose most of their marching-tetrahedra triangles, the shape does not change.
constexpr double kSimplifyRelativeError = 0.05;

Solid ThroughHoleZ(double x, double y, double diameter, double z_lo, double z_hi) {
  // Holes run 1 mm past both faces so no skin is left where the faces meet.
  return Cylinder(Axis::kZ, Vector2d(x, y), diameter / 2.0, z_lo - 1.0, z_hi + 1.0);
}

Solid SquareHoleZ(double x, double y, double side, double z_lo, double z_hi) {
  return Box(AlignedBox3d(Vector3d(x - side / 2, y - side / 2, z_lo),
                          Vector3d(x + side / 2, y + side / 2, z_hi)));
}

Solid BasePlate() {
  const double t = 10.0;
  const Solid plate =
      ChamferedBox(AlignedBox3d(Vector3d(-80.0, -50.0, 0.0), Vector3d(80.0, 50.0, t)), 1.0);
  std::vector<Solid> cuts = {
      SquareHoleZ(-60.0, 0.0, 10.2, t - 6.0, t + 1.0),
      SquareHoleZ(60.0, 0.0, 10.2, t - 6.0, t + 1.0), ThroughHoleZ(-30.0, 0.0, 10.2, 0.0, t),
      ThroughHoleZ(30.0, 0.0, 10.2, 0.0, t), ThroughHoleZ(0.0, 0.0, 12.2, 0.0, t)};
  for (const double x : {-60.0, 60.0})
    for (const double y : {-35.0, 35.0}) cuts.push_back(SquareHoleZ(x, y, 10.2, -1.0, t + 1.0));
  return Subtract(plate, Union(cuts));
}

Solid Pendulum() {
  const double t = 8.0;
  const Solid head = Cylinder(Axis::kZ, Vector2d(0.0, 0.0), 16.0, 0.0, t);
  const Solid arm =
      Extrude(Slot(Vector2d(10.0, 0.0), Vector2d(100.0, 0.0), 10.0), Axis::kZ, 0.0, t);
  const Solid body = FilletUnion(head, arm, 4.0);
  // The fillet's smooth minimum would also swell the flat faces; clip them back.
  const Solid clipped =
      Intersect(body, Box(AlignedBox3d(Vector3d(-20.0, -20.0, 0.0), Vector3d(115.0, 20.0, t))));
  return Subtract(
      clipped, Union(ThroughHoleZ(0.0, 0.0, 12.2, 0.0, t), ThroughHoleZ(100.0, 0.0, 6.0, 0.0, t)));
}

Solid Separator() {
  const double t = 8.0;
  const Solid plate = Box(AlignedBox3d(Vector3d(-50.0, -15.0, 0.0), Vector3d(50.0, 15.0, t)));
  const Solid boss = Cylinder(Axis::kZ, Vector2d::Zero(), 11.0, t - 1.0, t + 12.0);
  const Solid body = ChamferUnion(plate, boss, 1.5);
  const Solid clipped = Intersect(
      body, Box(AlignedBox3d(Vector3d(-50.0, -15.0, 0.0), Vector3d(50.0, 15.0, t + 12.0))));
  return Subtract(
      clipped, Union({ThroughHoleZ(-40.0, 0.0, 10.2, 0.0, t), ThroughHoleZ(40.0, 0.0, 10.2, 0.0, t),
                      ThroughHoleZ(0.0, 0.0, 12.2, 0.0, t + 12.0)}));
}

Solid RoundPeg() {
  return Revolve(RevolutionOutline({{0.0, 0.0},
                                    {4.0, 0.0},
                                    {5.0, 1.0},
                                    {5.0, 36.0},
                                    {7.0, 36.0},
                                    {7.0, 39.5},
                                    {6.5, 40.0},
                                    {0.0, 40.0}}),
                 Axis::kZ);
}

Solid SquarePeg() {
  const Solid square =
      ChamferedBox(AlignedBox3d(Vector3d(-5.0, -5.0, 0.0), Vector3d(5.0, 5.0, 32.0)), 0.8);
  return Union(square, Cylinder(Axis::kZ, Vector2d::Zero(), 4.0, 31.0, 40.0));
}

Solid Shaft() {
  return Revolve(
      RevolutionOutline(
          {{0.0, 0.0}, {5.0, 0.0}, {6.0, 1.0}, {6.0, 119.0}, {5.0, 120.0}, {0.0, 120.0}}),
      Axis::kZ);
}

Solid AngleBracket() {
  const double t = 6.0;
  const Solid foot = Box(AlignedBox3d(Vector3d(0.0, -20.0, 0.0), Vector3d(60.0, 20.0, t)));
  const Solid web = Box(AlignedBox3d(Vector3d(0.0, -20.0, 0.0), Vector3d(t, 20.0, 50.0)));
  const Solid body =
      Intersect(FilletUnion(foot, web, 4.0),
                Box(AlignedBox3d(Vector3d(0.0, -20.0, 0.0), Vector3d(60.0, 20.0, 50.0))));
  std::vector<Solid> holes;
  for (const double y : {-12.0, 12.0}) {
    holes.push_back(ThroughHoleZ(38.0, y, 6.6, 0.0, t));
    holes.push_back(Cylinder(Axis::kX, Vector2d(y, 32.0), 3.3, -1.0, t + 1.0));
  }
  return Subtract(body, Union(holes));
}

Solid Flange() {
  // Half-section of the ring in (r, z): bore at r = 12.5, hub to r = 25, disc to r = 50.
  const Profile section = Polygon({{12.5, 0.0},
                                   {48.5, 0.0},
                                   {50.0, 1.5},
                                   {50.0, 10.5},
                                   {48.5, 12.0},
                                   {28.0, 12.0},
                                   {25.0, 15.0},
                                   {25.0, 32.0},
                                   {12.5, 32.0}});
  return Subtract(Revolve(section, Axis::kZ), BoltCircleHoles(Axis::kZ, 6, 37.5, 4.5, -1.0, 13.0));
}

Solid CranfieldSolid(CranfieldPart part) {
  switch (part) {
    case CranfieldPart::kBasePlate:
      return BasePlate();
    case CranfieldPart::kPendulum:
      return Pendulum();
    case CranfieldPart::kSeparator:
      return Separator();
    case CranfieldPart::kRoundPeg:
      return RoundPeg();
    case CranfieldPart::kSquarePeg:
      return SquarePeg();
    case CranfieldPart::kShaft:
      return Shaft();
    case CranfieldPart::kAngleBracket:
      return AngleBracket();
    case CranfieldPart::kFlange:
      return Flange();
  }
  throw Error(ErrorCode::kInvalidArgument,
              "GenerateCranfieldPart: unknown part " + std::to_string(static_cast<int>(part)));
}

}  // namespace

std::vector<CranfieldPart> AllCranfieldParts() {
  return {CranfieldPart::kBasePlate,    CranfieldPart::kPendulum,  CranfieldPart::kSeparator,
          CranfieldPart::kRoundPeg,     CranfieldPart::kSquarePeg, CranfieldPart::kShaft,
          CranfieldPart::kAngleBracket, CranfieldPart::kFlange};
}

std::string PartName(CranfieldPart part) {
  switch (part) {
    case CranfieldPart::kBasePlate:
      return "base_plate";
    case CranfieldPart::kPendulum:
      return "pendulum";
    case CranfieldPart::kSeparator:
      return "separator";
    case CranfieldPart::kRoundPeg:
      return "round_peg";
    case CranfieldPart::kSquarePeg:
      return "square_peg";
    case CranfieldPart::kShaft:
      return "shaft";
    case CranfieldPart::kAngleBracket:
      return "angle_bracket";
    case CranfieldPart::kFlange:
      return "flange";
  }
  throw Error(ErrorCode::kInvalidArgument,
              "PartName: unknown part " + std::to_string(static_cast<int>(part)));
}

TriangleMesh GenerateCranfieldPart(CranfieldPart part, int resolution) {
  return MeshSolidSimplified(CranfieldSolid(part), resolution, kSimplifyRelativeError);
}

}  // namespace r3pm
