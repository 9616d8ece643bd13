#pragma once
// Parts with one known manufacturing defect, for checking the inspection
// (docs/BENCHMARKS.md, "Inspection: defects"): the nominal CAD model, the part
// as made, and where on the made part's surface the defect is. Both meshes come
// from SDF solids sampled on the same grid, so away from the defect they are the
// same mesh and any deviation there is the scan's or the registration's.
//
// The parts are one procedural family (sizes in mm, drawn per seed): a plate
// (90-140 mm long, 6-10 mm thick) with a grid of through holes, a raised pad near
// one end and a tab (a flange of the plate's thickness, 25-35 mm high) standing
// up flush with the other end. Every feature is small next to the plate, as real
// defects are, so a best-fit registration is held by the rest of the part. The
// same seed gives the same nominal part for every defect, bit for bit.

#include <cstdint>
#include <functional>
#include <string>

#include "r3pm/common/types.h"

namespace r3pm {

enum class PartDefect {
  kNone,         // a good part: made as drawn
  kShiftedFace,  // the pad's top face stands proud by face_shift
  kMissingHole,  // one of the holes was not drilled
  kBentFlange,   // the tab is bent outward by bend_deg about its root edge
};
const char* ToString(
    PartDefect defect);  // "none" | "shifted_face" | "missing_hole" | "bent_flange"
PartDefect PartDefectFromString(const std::string& text);  // throws kInvalidArgument

// Where a point of the made part's surface lies with respect to the defect.
enum class DefectZone {
  // The made surface is the nominal one, or moved by less than depth / 5 (and
  // by the mesher's rounding of edges the defect turned, a fraction of a cell).
  kNominal,
  kDefect,  // the made surface lies at least `depth` from the nominal surface
  kBorder,  // in between: the rims where the deviation ramps up, left out of checks
};

struct PartDefectSettings {
  double face_shift = 0.5;  // mm, kShiftedFace: outward, in (0, 5]
  double bend_deg = 2.0;    // kBentFlange: tip outward, in (0, 10]
  // mm, kMissingHole and kBentFlange: the least deviation of the defect zone
  // (the zone is where the defect moved the surface at least this far); in
  // (0, 2]. kShiftedFace's depth is face_shift.
  double zone_depth = 0.5;
  double grid_spacing = 0.5;  // mm between the SDF samples of both meshes, in [0.1, 2]
};

// Throws r3pm::Error (kInvalidArgument) naming the first setting out of range.
void ValidatePartDefectSettings(const PartDefectSettings& settings);

struct DefectivePart {
  PartDefect defect = PartDefect::kNone;
  TriangleMesh nominal;  // the CAD model
  TriangleMesh made;     // the part as made (the nominal mesh for kNone)
  double depth = 0;      // mm, as DefectZone::kDefect says
  // The zone of a point on or near (within a few tenths of a mm of) the made
  // part's surface, in the part's frame; kNominal everywhere for kNone.
  std::function<DefectZone(const Eigen::Vector3d&)> zone;
  std::string description;  // what is wrong, with its size and place
};

// The part of `seed` with `defect`. Deterministic; throws as
// ValidatePartDefectSettings.
DefectivePart MakeDefectivePart(PartDefect defect, uint64_t seed,
                                const PartDefectSettings& settings = {});

}  // namespace r3pm
