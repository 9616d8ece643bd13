#pragma once
// Inspection of an aligned scan against its CAD model (docs/ARCHITECTURE.md §2,
// step 7): each scan point's deviation from the CAD surface, its statistics,
// the shares within tolerance bands, the points out of tolerance and the share
// of the CAD surface the scan covered. Lengths are in the scan's unit, like
// every figure of a registration result.

#include <cstdint>
#include <optional>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/common/units.h"
#include "r3pm/inspection/surface_distance.h"

namespace r3pm {

struct CadModel;

struct InspectionSettings {
  // Half-widths of the tolerance bands, strictly increasing, finite and > 0, in
  // the scan's unit. Empty: 0.1, 0.3 and 1.0 mm converted to the scan's unit.
  std::vector<double> bands;
  // A point is out of tolerance when |deviation| > tolerance (scan unit). Absent:
  // the middle band of the defaults, 0.3 mm.
  std::optional<double> tolerance;
  // Points farther than this from the surface are not part of the part (clutter,
  // the fixture, flying pixels): counted as `unrelated`, left out of the
  // statistics. Absent: max(3 x the largest band, the registration's tolerance).
  std::optional<double> max_deviation;
  bool per_point = false;  // keep every point's deviation in the report
};

// Throws r3pm::Error (kInvalidArgument) naming the first setting that is wrong
// (bands not increasing, not finite or not positive; tolerance or max_deviation
// not finite or not positive).
void ValidateInspectionSettings(const InspectionSettings& settings);

// The tolerance Inspect applies, in the scan's unit: settings.tolerance, or the
// default 0.3 mm converted from the CAD model's unit by scan_to_cad_scale.
double InspectionTolerance(const InspectionSettings& settings, LengthUnit cad_unit,
                           double scan_to_cad_scale);

// Of the inspected points' signed deviations: std is the population's,
// percentiles interpolate linearly between the two nearest ranks. All 0 when no
// point was inspected.
struct DeviationStatistics {
  double mean = 0, std = 0, min = 0, max = 0;
  double p50 = 0, p90 = 0, p95 = 0, p99 = 0;  // of the signed deviation
};

struct BandShare {
  double limit = 0;     // half-width, scan unit
  uint64_t points = 0;  // |deviation| <= limit
  double share = 0;     // of the inspected points
};

struct InspectionReport {
  SurfaceKind reference = SurfaceKind::kMesh;  // kPoints: distances to CAD points, unsigned
  // Finite scan points within max_deviation: the statistics' population. Points
  // that were not finite are in neither count.
  uint64_t inspected = 0;
  uint64_t unrelated = 0;  // finite scan points beyond max_deviation
  double max_deviation = 0;
  DeviationStatistics deviation;
  std::vector<BandShare> bands;
  double tolerance = 0;
  uint64_t out_of_tolerance = 0;  // inspected points with |deviation| > tolerance
  // Area-weighted share of the CAD surface with an inspected scan point within
  // coverage_radius (the registration's tolerance plus the scan's spacing): the
  // share of the CAD model's evaluation_points (an area-uniform sample) that
  // have one. The spacing, unless given, is the median nearest-neighbour
  // distance of up to 2000 evenly strided inspected points.
  double coverage = 0;
  double coverage_radius = 0;
  // Per scan point, in the scan's order (every point given to Inspect), when
  // settings.per_point; NaN for points that were not finite. Points beyond
  // max_deviation keep their deviation (the gate only shapes the statistics).
  std::vector<float> deviations;
};

struct InspectionInput {
  const Points& scan;                 // every point as received, scan unit (NaN allowed)
  const Eigen::Matrix4d& transform;   // scan -> CAD frame, scan unit (the registration's)
  double scan_to_cad_scale = 1.0;     // CAD unit per scan unit
  double registration_tolerance = 0;  // the registration's tau, scan unit
  double scan_spacing = 0;            // median nearest-neighbour spacing, scan unit (0: estimate)
  int threads = 1;
};

// Throws kInvalidArgument on bad settings (ValidateInspectionSettings) or input
// (a scale not positive and finite, a non-finite transform, a negative or
// non-finite tolerance or spacing); kFailedPrecondition when the CAD model has
// no surface (built without one).
InspectionReport Inspect(const InspectionInput& input, const CadModel& cad,
                         const InspectionSettings& settings);

}  // namespace r3pm
