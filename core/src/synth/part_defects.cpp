#include "r3pm/synth/part_defects.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/synth/marching_simplify.h"
#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_primitives.h"

namespace r3pm {
namespace {

using Eigen::AlignedBox3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

// As the other generated parts: edge collapse within 5 % of a grid cell.
constexpr double kSimplifyRelativeError = 0.05;
// Stream for the missing hole's draw, so the nominal layout is the same for every defect.
constexpr uint64_t kDefectSalt = 0xD3FEC7ULL;
// mm the grid reaches past the nominal part: a 35 mm tab bent 10 degrees moves 6.1 mm.
constexpr double kGridReach = 7.0;

struct Hole {
  Vector2d centre;
  double radius = 0;
};

// The family's layout along x: pad near -x, holes in the middle, the tab at +x.
struct Layout {
  double length = 0, width = 0, thickness = 0;  // the plate: |x| <= L/2, |y| <= W/2, z in [0, T]
  AlignedBox3d pad;                             // sunk 1 mm into the plate
  std::vector<Hole> holes;
  AlignedBox3d tab;  // x in [L/2 - T, L/2], z from 0 (inside the plate) to T + height
  double tab_height = 0;
};

Layout DrawLayout(uint64_t seed) {
  Rng rng(seed);
  Layout l;
  l.length = rng.Uniform(90.0, 140.0);
  l.width = l.length * rng.Uniform(0.5, 0.75);
  l.thickness = rng.Uniform(6.0, 10.0);
  const double half_l = l.length / 2, half_w = l.width / 2, t = l.thickness;

  const double pad_start = -half_l + rng.Uniform(6.0, 10.0);
  const double pad_length = l.length * rng.Uniform(0.12, 0.18);
  const double pad_width = l.width * rng.Uniform(0.3, 0.5);
  const double pad_height = rng.Uniform(3.0, 6.0);
  const double pad_y = rng.Uniform(-(half_w - pad_width / 2 - 5.0), half_w - pad_width / 2 - 5.0);
  l.pad = AlignedBox3d(Vector3d(pad_start, pad_y - pad_width / 2, t - 1.0),
                       Vector3d(pad_start + pad_length, pad_y + pad_width / 2, t + pad_height));

  const double tab_width = l.width * rng.Uniform(0.2, 0.35);
  const double tab_y = rng.Uniform(-(half_w - tab_width / 2 - 5.0), half_w - tab_width / 2 - 5.0);
  l.tab_height = rng.Uniform(25.0, 35.0);
  l.tab = AlignedBox3d(Vector3d(half_l - t, tab_y - tab_width / 2, 0.0),
                       Vector3d(half_l, tab_y + tab_width / 2, t + l.tab_height));

  // Holes at least 8 mm from the pad and the tab, on pitches of 20 mm or more.
  const double x0 = pad_start + pad_length + 8.0, x1 = half_l - t - 8.0;
  const int nx = std::clamp(static_cast<int>(rng.UniformInt(2, 4)), 1,
                            std::max(1, static_cast<int>((x1 - x0) / 20.0)));
  const int ny = std::clamp(static_cast<int>(rng.UniformInt(1, 3)), 1,
                            std::max(1, static_cast<int>(l.width / 20.0)));
  const double pitch_x = (x1 - x0) / nx, pitch_y = l.width / ny;
  const double radius = rng.Uniform(3.0, std::min(6.0, 0.3 * std::min(pitch_x, pitch_y)));
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      l.holes.push_back(
          {Vector2d(x0 + (i + 0.5) * pitch_x, -half_w + (j + 0.5) * pitch_y), radius});
  return l;
}

// The tab's bend: a turn about its root edge (the line x = L/2, z = T along y)
// that tilts its tip outward, to +x.
Eigen::Isometry3d Bend(const Layout& l, double degrees) {
  const Vector3d pivot(l.length / 2, 0.0, l.thickness);
  return Eigen::Translation3d(pivot) *
         Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, Vector3d::UnitY()) *
         Eigen::Translation3d(-pivot);
}

Solid PartSolid(const Layout& l, const std::vector<Hole>& holes, const AlignedBox3d& pad,
                const Eigen::Isometry3d& tab_pose) {
  const double half_l = l.length / 2, half_w = l.width / 2, t = l.thickness;
  const Solid plate =
      Box(AlignedBox3d(Vector3d(-half_l, -half_w, 0.0), Vector3d(half_l, half_w, t)));
  std::vector<Solid> cuts;
  // Holes run 1 mm past both faces so no skin is left where the faces meet.
  for (const Hole& h : holes) cuts.push_back(Cylinder(Axis::kZ, h.centre, h.radius, -1.0, t + 1.0));
  const Solid drilled = cuts.empty() ? plate : Subtract(plate, Union(cuts));
  // The tab reaches down through the plate, so its turned root stays inside it.
  return Union({drilled, Box(pad), Transform(Box(l.tab), tab_pose)});
}

bool Inside(const AlignedBox3d& box, const Vector3d& p, double grow) {
  return (p.array() >= box.min().array() - grow).all() &&
         (p.array() <= box.max().array() + grow).all();
}

std::string Format(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char text[160];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

}  // namespace

const char* ToString(PartDefect defect) {
  switch (defect) {
    case PartDefect::kNone:
      return "none";
    case PartDefect::kShiftedFace:
      return "shifted_face";
    case PartDefect::kMissingHole:
      return "missing_hole";
    case PartDefect::kBentFlange:
      return "bent_flange";
  }
  return "?";
}

PartDefect PartDefectFromString(const std::string& text) {
  for (PartDefect d : {PartDefect::kNone, PartDefect::kShiftedFace, PartDefect::kMissingHole,
                       PartDefect::kBentFlange})
    if (text == ToString(d)) return d;
  throw Error(
      ErrorCode::kInvalidArgument,
      "unknown part defect '" + text + "' (none, shifted_face, missing_hole or bent_flange)");
}

void ValidatePartDefectSettings(const PartDefectSettings& s) {
  const auto check = [](bool ok, const char* what, double value) {
    if (!ok)
      throw Error(ErrorCode::kInvalidArgument, std::string("part defect settings: ") + what + " (" +
                                                   std::to_string(value) + ")");
  };
  check(s.face_shift > 0 && s.face_shift <= 5, "face_shift must lie in (0, 5] mm", s.face_shift);
  check(s.bend_deg > 0 && s.bend_deg <= 10, "bend_deg must lie in (0, 10]", s.bend_deg);
  check(s.zone_depth > 0 && s.zone_depth <= 2, "zone_depth must lie in (0, 2] mm", s.zone_depth);
  check(s.grid_spacing >= 0.1 && s.grid_spacing <= 2, "grid_spacing must lie in [0.1, 2] mm",
        s.grid_spacing);
}

DefectivePart MakeDefectivePart(PartDefect defect, uint64_t seed,
                                const PartDefectSettings& settings) {
  ValidatePartDefectSettings(settings);
  const Layout l = DrawLayout(seed);
  const double t = l.thickness;
  // Beyond the defect's own reach, the marching mesh rounds edges off by about
  // a cell: the border zones reach this far past the features' edges.
  const double margin = std::max({1.0, 3.0 * settings.grid_spacing, settings.zone_depth});

  DefectivePart part;
  part.defect = defect;
  std::vector<Hole> holes = l.holes;
  AlignedBox3d pad = l.pad;
  Eigen::Isometry3d tab_pose = Eigen::Isometry3d::Identity();
  part.zone = [](const Vector3d&) { return DefectZone::kNominal; };
  switch (defect) {
    case PartDefect::kNone:
      part.description = "good part";
      break;
    case PartDefect::kShiftedFace: {
      const double shift = settings.face_shift;
      pad.max().z() += shift;
      part.depth = shift;
      part.description = Format("pad top face (%.1f x %.1f mm) %.2f mm proud", l.pad.sizes().x(),
                                l.pad.sizes().y(), shift);
      // The whole top face moved by `shift` (the point above it lies `shift` over
      // the nominal face); its edges and the walls' new strip below them are border.
      const AlignedBox3d nominal_pad = l.pad;
      part.zone = [nominal_pad, margin](const Vector3d& p) {
        const double top = nominal_pad.max().z();
        const bool over_face =
            p.x() >= nominal_pad.min().x() + margin && p.x() <= nominal_pad.max().x() - margin &&
            p.y() >= nominal_pad.min().y() + margin && p.y() <= nominal_pad.max().y() - margin;
        if (over_face && p.z() > top - margin) return DefectZone::kDefect;
        AlignedBox3d near = nominal_pad;
        near.min().z() = top - margin;
        return Inside(near, p, margin) ? DefectZone::kBorder : DefectZone::kNominal;
      };
      break;
    }
    case PartDefect::kMissingHole: {
      const auto k = static_cast<size_t>(
          Rng(seed ^ kDefectSalt).UniformInt(0, static_cast<int64_t>(l.holes.size()) - 1));
      const Hole missing = l.holes[k];
      holes.erase(holes.begin() + static_cast<std::ptrdiff_t>(k));
      part.depth = settings.zone_depth;
      part.description = Format("hole d%.1f at (%.1f, %.1f) not drilled", 2 * missing.radius,
                                missing.centre.x(), missing.centre.y());
      // The made part has the plate's faces where the hole was: a point of them
      // at distance rho from the axis lies radius - rho from the nearest nominal
      // surface, the hole's wall. The rim ring within depth of the wall is border,
      // and so is the ring just outside, where the nominal rim's edge was.
      const double depth = settings.zone_depth;
      part.zone = [missing, depth, margin](const Vector3d& p) {
        const double rho = (p.head<2>() - missing.centre).norm();
        if (rho <= missing.radius - depth) return DefectZone::kDefect;
        return rho <= missing.radius + margin ? DefectZone::kBorder : DefectZone::kNominal;
      };
      break;
    }
    case PartDefect::kBentFlange: {
      tab_pose = Bend(l, settings.bend_deg);
      const double sine = std::sin(settings.bend_deg * std::numbers::pi / 180.0);
      part.depth = settings.zone_depth;
      part.description =
          Format("tab (%.1f mm wide, %.1f mm high) bent %.2f deg, tip %.2f mm out",
                 l.tab.sizes().y(), l.tab_height, settings.bend_deg, l.tab_height * sine);
      // In the tab's own (unbent) frame, a point of its broad faces at height s
      // over the root edge lies s sin(bend) from the nominal face (the inner face
      // a little more); it lies nearer other nominal faces only within `margin`
      // of the tab's sides and tip. Below where the bend moved it by depth / 5 the
      // tab is nominal.
      const Eigen::Isometry3d unbend = tab_pose.inverse();
      const AlignedBox3d tab = l.tab;
      const double depth = settings.zone_depth, height = l.tab_height;
      part.zone = [unbend, tab, t, sine, depth, height, margin](const Vector3d& p) {
        const Vector3d q = unbend * p;
        const double s = q.z() - t;
        if (s * sine < 0.2 * depth || !Inside(tab, q, margin)) return DefectZone::kNominal;
        const bool broad_face = q.y() >= tab.min().y() + margin &&
                                q.y() <= tab.max().y() - margin && s <= height - margin;
        return broad_face && s * sine >= depth ? DefectZone::kDefect : DefectZone::kBorder;
      };
      break;
    }
  }

  Solid nominal = PartSolid(l, l.holes, l.pad, Eigen::Isometry3d::Identity());
  Solid made = PartSolid(l, holes, pad, tab_pose);
  // One grid for both, the same whatever the defect: the same samples away from
  // the defect give the same mesh, and the same nominal mesh for every defect.
  // The largest shift and bend the settings allow stay within kGridReach.
  const AlignedBox3d bounds(nominal.bounds.min().array() - kGridReach,
                            nominal.bounds.max().array() + kGridReach);
  if (!bounds.contains(made.bounds))
    throw Error(ErrorCode::kInternal, "MakeDefectivePart: the defect left the part's grid");
  nominal.bounds = made.bounds = bounds;
  const int resolution =
      static_cast<int>(std::ceil(bounds.sizes().maxCoeff() / settings.grid_spacing));
  if (resolution > 1024)
    throw Error(ErrorCode::kInvalidArgument, "part defect settings: grid_spacing " +
                                                 std::to_string(settings.grid_spacing) +
                                                 " mm needs more than 1024 cells along the part");
  part.nominal = MeshSolidSimplified(nominal, resolution, kSimplifyRelativeError);
  part.made = defect == PartDefect::kNone
                  ? part.nominal
                  : MeshSolidSimplified(made, resolution, kSimplifyRelativeError);
  return part;
}

}  // namespace r3pm
