#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "r3pm/common/random.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/marching_simplify.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_features.h"
#include "r3pm/synth/sdf_primitives.h"
#include "r3pm/synth/sdf_profile.h"

// Random industrial parts for training. Each family draws its dimensions from one
// overall size L (mm); walls and plates are kept at least L / 16 thick so that the
// default grid (64 cells along the longest side) puts four cells across them, and
// holes are kept inside their walls so a feature never cuts the part away.

namespace r3pm {
namespace {

using Eigen::AlignedBox3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kMinWallFraction = 1.0 / 16.0;
// Edge collapse may move the surface by this fraction of a grid cell.
constexpr double kSimplifyRelativeError = 0.05;

double Draw(Rng& rng, double lo, double hi) {
  return rng.Uniform(lo, hi);
}
bool Chance(Rng& rng, double p) {
  return rng.Uniform() < p;
}
int DrawInt(Rng& rng, int lo, int hi) {
  return static_cast<int>(rng.UniformInt(lo, hi));
}

Solid HoleZ(double x, double y, double radius, double z_lo, double z_hi) {
  return Cylinder(Axis::kZ, Vector2d(x, y), radius, z_lo - 1.0, z_hi + 1.0);
}

// A block with sharp, chamfered or rounded edges.
Solid EdgedBox(Rng& rng, const AlignedBox3d& box) {
  const double shortest = box.sizes().minCoeff();
  switch (DrawInt(rng, 0, 2)) {
    case 1:
      return ChamferedBox(box, shortest * Draw(rng, 0.05, 0.2));
    case 2:
      return RoundedBox(box, shortest * Draw(rng, 0.05, 0.25));
    default:
      return Box(box);
  }
}

// Plate in z = [0, t] with a grid of holes, slots and an optional blind pocket.
Solid Plate(Rng& rng, double size) {
  const double a = size;
  const double b = size * Draw(rng, 0.35, 1.0);
  const double t = size * Draw(rng, kMinWallFraction, 0.18);
  const Solid body =
      EdgedBox(rng, AlignedBox3d(Vector3d(-a / 2, -b / 2, 0.0), Vector3d(a / 2, b / 2, t)));
  std::vector<Solid> cuts;
  const int nx = DrawInt(rng, 1, 4);
  const int ny = DrawInt(rng, 1, 3);
  const double pitch_x = a / (nx + 1);
  const double pitch_y = b / (ny + 1);
  const double radius = std::min(pitch_x, pitch_y) * Draw(rng, 0.12, 0.3);
  for (int i = 1; i <= nx; ++i)
    for (int j = 1; j <= ny; ++j)
      if (cuts.empty() || Chance(rng, 0.8))
        cuts.push_back(HoleZ(-a / 2 + i * pitch_x, -b / 2 + j * pitch_y, radius, 0.0, t));
  // Slots run along x in the bands between hole rows (or along the plate's edge band).
  const int slots = DrawInt(rng, 0, 2);
  for (int s = 0; s < slots; ++s) {
    // Closed slots only: both ends stay a tenth of the plate from its edges.
    const double y = -b / 2 + pitch_y * (DrawInt(rng, 0, ny) + 0.5);
    const double r = std::min(pitch_y * 0.2, radius);
    const double half_length = a * Draw(rng, 0.08, 0.25);
    const double room = a / 2 - 0.1 * a - half_length - r;
    const double x = Draw(rng, -room, room);
    cuts.push_back(Extrude(Slot(Vector2d(x - half_length, y), Vector2d(x + half_length, y), r),
                           Axis::kZ, -1.0, t + 1.0));
  }
  if (Chance(rng, 0.3)) {
    const double depth = t * Draw(rng, 0.3, 0.6);
    const double px = a * Draw(rng, 0.1, 0.25);
    const double py = b * Draw(rng, 0.1, 0.25);
    cuts.push_back(Box(AlignedBox3d(Vector3d(-px, -py, t - depth), Vector3d(px, py, t + 1.0))));
  }
  return Subtract(body, Union(cuts));
}

// L, T or U profile in the (x, z) plane, extruded along y, with holes in its flanges.
Solid Bracket(Rng& rng, double size) {
  const double a = size;                                      // foot length
  const double h = size * Draw(rng, 0.4, 0.9);                // height
  const double w = size * Draw(rng, 0.3, 0.7);                // width along y
  const double t = size * Draw(rng, kMinWallFraction, 0.14);  // plate thickness
  const int kind = DrawInt(rng, 0, 2);
  std::vector<Vector2d> xz;
  double web_x = 0.0;  // where the web's mid-plane stands
  if (kind == 0) {     // L
    xz = {{0, 0}, {a, 0}, {a, t}, {t, t}, {t, h}, {0, h}};
    web_x = t / 2;
  } else if (kind == 1) {  // inverted T
    xz = {{-a / 2, 0}, {a / 2, 0},  {a / 2, t},  {t / 2, t},
          {t / 2, h},  {-t / 2, h}, {-t / 2, t}, {-a / 2, t}};
  } else {  // U
    xz = {{-a / 2, 0},    {a / 2, 0},      {a / 2, h},      {a / 2 - t, h},
          {a / 2 - t, t}, {-a / 2 + t, t}, {-a / 2 + t, h}, {-a / 2, h}};
    web_x = -a / 2 + t / 2;
  }
  // Axis kY extrudes a profile given in (z, x).
  std::vector<Vector2d> zx;
  for (const Vector2d& p : xz) zx.emplace_back(p.y(), p.x());
  const Solid body = Extrude(Polygon(zx), Axis::kY, -w / 2, w / 2);

  // Foot holes go in the free span of the foot beside the web(s), web holes through
  // the web above the foot; radii leave a wall of at least a quarter hole each side.
  const double foot_lo = kind == 0 ? t : (kind == 1 ? t / 2 : -a / 2 + t);
  const double foot_hi = kind == 2 ? a / 2 - t : (kind == 1 ? a / 2 : a);
  const double r = std::min({w / 2, h - t, foot_hi - foot_lo}) * Draw(rng, 0.12, 0.3);
  const int per_flange = DrawInt(rng, 1, 2);
  std::vector<Solid> holes;
  for (int i = 0; i < per_flange; ++i) {
    const double y = per_flange == 1 ? 0.0 : (i == 0 ? -w / 4 : w / 4);
    const double x = foot_lo + 1.25 * r + (foot_hi - foot_lo - 2.5 * r) * Draw(rng, 0.2, 0.8);
    holes.push_back(HoleZ(x, y, r, 0.0, t));
    if (kind == 1) holes.push_back(HoleZ(-x, y, r, 0.0, t));
    const double z = t + 1.25 * r + (h - t - 2.5 * r) * Draw(rng, 0.3, 0.8);
    holes.push_back(Cylinder(Axis::kX, Vector2d(y, z), r, web_x - t, web_x + t));
  }
  return Subtract(body, Union(holes));
}

// Disc with a hub, a bore and a bolt circle, revolved about z.
Solid Flange(Rng& rng, double size) {
  const double R = size / 2;
  const double disc = size * Draw(rng, kMinWallFraction, 0.15);
  const double hub_r = R * Draw(rng, 0.35, 0.6);
  const double hub_h = disc + size * Draw(rng, 0.05, 0.35);
  const double bore = hub_r * Draw(rng, 0.3, 0.65);
  const double c = std::min(disc, R - hub_r) * Draw(rng, 0.05, 0.2);
  const Solid body = Revolve(Polygon({{bore, 0.0},
                                      {R - c, 0.0},
                                      {R, c},
                                      {R, disc - c},
                                      {R - c, disc},
                                      {hub_r + c, disc},
                                      {hub_r, disc + c},
                                      {hub_r, hub_h},
                                      {bore, hub_h}}),
                             Axis::kZ);
  std::vector<Solid> cuts;
  const int bolts = DrawInt(rng, 3, 12);
  const double pitch = (hub_r + R) / 2;
  const double radial_room = (R - hub_r) / 2 * 0.6;
  const double wedge_room = pitch * std::sin(std::numbers::pi / bolts) * 0.7;
  cuts.push_back(BoltCircleHoles(Axis::kZ, bolts, pitch,
                                 std::min(radial_room, wedge_room) * Draw(rng, 0.5, 1.0), -1.0,
                                 disc + 1.0, Draw(rng, 0.0, std::numbers::pi)));
  if (Chance(rng, 0.4)) {  // keyway in the bore
    const double kw = bore * Draw(rng, 0.3, 0.5);
    cuts.push_back(Box(AlignedBox3d(Vector3d(-kw / 2, 0.0, -1.0),
                                    Vector3d(kw / 2, bore + (hub_r - bore) * 0.4, hub_h + 1.0))));
  }
  return Subtract(body, Union(cuts));
}

// Stepped shaft along z with chamfered shoulders, an optional keyseat and cross hole.
Solid SteppedShaft(Rng& rng, double size) {
  const int steps = DrawInt(rng, 2, 5);
  std::vector<double> radius(steps), length(steps);
  const double base = size * Draw(rng, 0.06, 0.15);
  for (int i = 0; i < steps; ++i) {
    radius[i] = std::max(base * Draw(rng, 0.6, 1.8), size * kMinWallFraction / 1.5);
    length[i] = Draw(rng, 0.5, 1.5);
  }
  double total = 0.0;
  for (double l : length) total += l;
  for (double& l : length) l *= size / total;
  std::vector<Vector2d> outline = {{0.0, 0.0}};
  double z = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double c = std::min(radius[i], length[i]) * Draw(rng, 0.05, 0.15);
    const double prev = i == 0 ? 0.0 : radius[i - 1];
    const double next = i + 1 == steps ? 0.0 : radius[i + 1];
    // Chamfer a step's start (end) only where it stands proud of its neighbour.
    if (radius[i] > prev + c) {
      outline.emplace_back(radius[i] - c, z);
      outline.emplace_back(radius[i], z + c);
    } else {
      outline.emplace_back(radius[i], z);
    }
    z += length[i];
    if (radius[i] > next + c) {
      outline.emplace_back(radius[i], z - c);
      outline.emplace_back(radius[i] - c, z);
    } else {
      outline.emplace_back(radius[i], z);
    }
  }
  outline.emplace_back(0.0, z);
  // Consecutive equal points appear where two steps share a radius; drop them.
  outline.erase(std::unique(outline.begin(), outline.end()), outline.end());
  Solid shaft = Revolve(RevolutionOutline(outline), Axis::kZ);

  const int k = DrawInt(rng, 0, steps - 1);
  double z0 = 0.0;
  for (int i = 0; i < k; ++i) z0 += length[i];
  const double width = radius[k] * Draw(rng, 0.4, 0.7);
  if (Chance(rng, 0.7) && length[k] > 2.0 * width)
    shaft = Subtract(shaft, Keyseat(Axis::kZ, radius[k], width, radius[k] * Draw(rng, 0.2, 0.35),
                                    z0 + 0.25 * width + 0.1 * length[k], z0 + 0.9 * length[k]));
  if (Chance(rng, 0.3)) {
    const int j = DrawInt(rng, 0, steps - 1);
    double zj = length[j] / 2;
    for (int i = 0; i < j; ++i) zj += length[i];
    const double hole = std::min(radius[j] * 0.35, length[j] * 0.3);
    shaft =
        Subtract(shaft, Cylinder(Axis::kX, Vector2d(0.0, zj), hole, -radius[j] - 1, radius[j] + 1));
  }
  return shaft;
}

// Spur gear in z = [0, face] with a bore, optional keyway, hub and lightening holes.
Solid Gear(Rng& rng, double size) {
  const int teeth = DrawInt(rng, 10, 36);
  const double module = size / (teeth + 2);
  const double root = module * (teeth / 2.0 - 1.25);
  const double face = std::max(size * Draw(rng, 0.1, 0.35), size * kMinWallFraction);
  Solid gear = Extrude(SpurGearOutline(teeth, module), Axis::kZ, 0.0, face);
  double top = face;
  const double bore = root * Draw(rng, 0.15, 0.35);
  if (Chance(rng, 0.4)) {
    const double hub_r = std::min(bore * Draw(rng, 1.5, 2.2), root * 0.8);
    top = face + size * Draw(rng, 0.05, 0.2);
    gear = Union(gear, Cylinder(Axis::kZ, Vector2d::Zero(), hub_r, face - 1.0, top));
  }
  std::vector<Solid> cuts = {HoleZ(0.0, 0.0, bore, 0.0, top)};
  if (Chance(rng, 0.5)) {
    const double kw = bore * Draw(rng, 0.5, 0.8);
    cuts.push_back(
        Box(AlignedBox3d(Vector3d(-kw / 2, 0.0, -1.0), Vector3d(kw / 2, bore * 1.3, top + 1.0))));
  }
  const double ring_in = bore * 2.2;
  const double ring_out = root * 0.8;
  if (teeth > 18 && ring_out - ring_in > 0.2 * root && Chance(rng, 0.5)) {
    const int n = DrawInt(rng, 4, 8);
    const double pitch = (ring_in + ring_out) / 2;
    const double r =
        std::min((ring_out - ring_in) / 2 * 0.8, pitch * std::sin(std::numbers::pi / n) * 0.7);
    cuts.push_back(BoltCircleHoles(Axis::kZ, n, pitch, r, -1.0, face + 1.0, Draw(rng, 0.0, 1.0)));
  }
  return Subtract(gear, Union(cuts));
}

// Round, square or hexagonal peg along z with a neck or collar.
Solid Peg(Rng& rng, double size) {
  const double length = size;
  const double r = std::max(size * Draw(rng, 0.08, 0.2), size * kMinWallFraction);
  const double split = length * Draw(rng, 0.6, 0.85);
  const double c = r * Draw(rng, 0.05, 0.2);
  switch (DrawInt(rng, 0, 2)) {
    case 0: {
      const double collar = r * Draw(rng, 1.2, 1.6);
      return Revolve(RevolutionOutline({{0.0, 0.0},
                                        {r - c, 0.0},
                                        {r, c},
                                        {r, split},
                                        {collar, split},
                                        {collar, length - c},
                                        {collar - c, length},
                                        {0.0, length}}),
                     Axis::kZ);
    }
    case 1: {
      const Solid square =
          ChamferedBox(AlignedBox3d(Vector3d(-r, -r, 0.0), Vector3d(r, r, split)), c);
      return Union(square, Cylinder(Axis::kZ, Vector2d::Zero(), r * Draw(rng, 0.5, 0.85),
                                    split - 1.0, length));
    }
    default: {
      // A hexagon head on a round shank, like a bolt blank.
      const Solid head =
          Extrude(RegularPolygon(6, 2.0 * r * Draw(rng, 1.3, 1.8)), Axis::kZ, split, length);
      return Union(head, Cylinder(Axis::kZ, Vector2d::Zero(), r, 0.0, split + 1.0));
    }
  }
}

// Box-shaped housing: an edged block with an open pocket, corner bosses and wall holes.
Solid Housing(Rng& rng, double size) {
  const double a = size;
  const double b = size * Draw(rng, 0.5, 1.0);
  const double h = size * Draw(rng, 0.3, 0.8);
  const double wall = size * Draw(rng, kMinWallFraction, 0.12);
  Solid body =
      EdgedBox(rng, AlignedBox3d(Vector3d(-a / 2, -b / 2, 0.0), Vector3d(a / 2, b / 2, h)));
  const double floor = std::max(wall, h * Draw(rng, 0.1, 0.4));
  const double corner = Draw(rng, 0.0, 0.9) * (std::min(a, b) / 2 - wall);
  const Solid pocket =
      Extrude(RoundedRectangle(Eigen::AlignedBox2d(Vector2d(-a / 2 + wall, -b / 2 + wall),
                                                   Vector2d(a / 2 - wall, b / 2 - wall)),
                               corner),
              Axis::kZ, floor, h + 1.0);
  body = Subtract(body, pocket);
  std::vector<Solid> cuts;
  if (Chance(rng, 0.6)) {  // corner bosses with tapped-hole stand-ins
    const double boss_r = std::min(wall * Draw(rng, 1.2, 2.0), std::min(a, b) / 6);
    const double hole_r = boss_r * 0.45;
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0}) {
        const double x = sx * (a / 2 - wall - boss_r * 0.6);
        const double y = sy * (b / 2 - wall - boss_r * 0.6);
        body = Union(body, Cylinder(Axis::kZ, Vector2d(x, y), boss_r, floor - 1.0, h - wall));
        cuts.push_back(Cylinder(Axis::kZ, Vector2d(x, y), hole_r, h * 0.5, h));
      }
  }
  if (Chance(rng, 0.6)) {  // a hole through one or both end walls
    const double r = std::min(h - floor, b) * Draw(rng, 0.15, 0.3);
    const double z = floor + (h - floor) * 0.5;
    cuts.push_back(Cylinder(Axis::kX, Vector2d(0.0, z), r, -a / 2 - 1.0,
                            Chance(rng, 0.5) ? a / 2 + 1.0 : -a / 2 + wall + 1.0));
  }
  if (Chance(rng, 0.5)) {  // holes in the floor
    const int n = DrawInt(rng, 1, 3);
    const double r = std::min(a, b) * Draw(rng, 0.04, 0.08);
    for (int i = 0; i < n; ++i) cuts.push_back(HoleZ(-a / 4 + i * (a / 4), 0.0, r, 0.0, floor));
  }
  return cuts.empty() ? body : Subtract(body, Union(cuts));
}

constexpr int kSingleFamilies = 7;

Solid SingleFamilyPart(Rng& rng, int family, double size) {
  switch (family) {
    case 0:
      return Plate(rng, size);
    case 1:
      return Bracket(rng, size);
    case 2:
      return Flange(rng, size);
    case 3:
      return SteppedShaft(rng, size);
    case 4:
      return Gear(rng, size);
    case 5:
      return Peg(rng, size);
    default:
      return Housing(rng, size);
  }
}

// The most interior point among a few random points in the solid's box.
Vector3d DeepPoint(Rng& rng, const Solid& solid) {
  Vector3d best = solid.bounds.center();
  double depth = solid(best);
  for (int i = 0; i < 64; ++i) {
    const Vector3d p = solid.bounds.min() + solid.bounds.sizes().cwiseProduct(Vector3d(
                                                rng.Uniform(), rng.Uniform(), rng.Uniform()));
    const double d = solid(p);
    if (d < depth) {
      depth = d;
      best = p;
    }
  }
  return best;
}

// One of the 24 rotations that map axes to axes, drawn at random.
Eigen::Matrix3d AxisAlignedRotation(Rng& rng) {
  const int first = DrawInt(rng, 0, 2);
  const int second = (first + DrawInt(rng, 1, 2)) % 3;
  Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
  r(first, 0) = Chance(rng, 0.5) ? 1.0 : -1.0;
  r(second, 1) = Chance(rng, 0.5) ? 1.0 : -1.0;
  r.col(2) = r.col(0).cross(r.col(1));
  return r;
}

// 2 or 3 parts joined: each new one is turned and placed so that an interior point
// of it coincides with an interior point of what is there, so the union is one body.
Solid CompoundPart(Rng& rng, double size) {
  Solid part = SingleFamilyPart(rng, DrawInt(rng, 0, kSingleFamilies - 1), size);
  const int extra = DrawInt(rng, 1, 2);
  for (int i = 0; i < extra; ++i) {
    const Solid piece =
        SingleFamilyPart(rng, DrawInt(rng, 0, kSingleFamilies - 1), size * Draw(rng, 0.4, 0.8));
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = AxisAlignedRotation(rng);
    const Vector3d anchor = DeepPoint(rng, part);
    pose.translation() = anchor - pose.linear() * DeepPoint(rng, piece);
    part = Union(part, Transform(piece, pose));
  }
  return part;
}

bool IsUsable(const TriangleMesh& mesh) {
  return !mesh.empty() && IsClosedAndOriented(mesh) && SignedVolume(mesh) > 0.0;
}

}  // namespace

TriangleMesh GenerateRandomPart(uint64_t seed, int resolution) {
  // A draw that leaves nothing meshable (a feature finer than the grid) is redrawn
  // from a derived stream; the fallback block makes the result never empty.
  constexpr int kAttempts = 8;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    Rng rng(seed + 0x51ED2701F3A5C2B9ULL * static_cast<uint64_t>(attempt));
    const double size = Draw(rng, 30.0, 200.0);
    const int family = DrawInt(rng, 0, kSingleFamilies);  // the last one is a compound
    const Solid solid =
        family == kSingleFamilies ? CompoundPart(rng, size) : SingleFamilyPart(rng, family, size);
    TriangleMesh mesh = MeshSolidSimplified(solid, resolution, kSimplifyRelativeError);
    if (IsUsable(mesh)) return mesh;
  }
  return MeshSolidSimplified(
      ChamferedBox(AlignedBox3d(Vector3d(-20, -15, 0), Vector3d(20, 15, 10)), 1.0), resolution,
      kSimplifyRelativeError);
}

}  // namespace r3pm
