#pragma once
// The last refinement of a pose before it is inspected (docs/ARCHITECTURE.md
// §2, step 7): a trimmed point-to-plane ICP of the scan onto the exact CAD
// mesh. The fine stage fits a sample of the CAD model with a tolerance of
// about 1 % of its size, which leaves a pose too coarse for a tolerance of
// tenths of a millimetre; the mesh itself gives the exact closest points.
//
// The trim starts at the registration's tolerance and halves every few
// iterations down to a floor (the inspection's tolerance, or 3 x the scan's
// noise if that is wider): a scan point farther than the current trim from the
// surface does not drive the fit, so a defect (a face proud, a bent tab) does
// not pull the part onto itself once the fit has closed in, and clutter never
// does. Lengths are in the scan's unit, like every figure of a registration.

#include <cstdint>

#include "r3pm/common/types.h"
#include "r3pm/inspection/surface_distance.h"

namespace r3pm {

struct SurfaceFitSettings {
  // Scan points that drive the fit: one per cell of a grid over the scan
  // (evenly spread over what it saw, whatever its density), at most this many.
  Eigen::Index max_points = 4000;
  int max_iterations = 30;
  int iterations_per_trim = 3;  // at one trim before it halves (sooner once converged)
  // Fewer of the fit's points than this share (or than 6) within the trim:
  // the scan does not lie on the surface at this pose, and the start is kept.
  double min_inlier_share = 0.05;
  // Converged when no point of the part moves more than this share of the
  // CAD model's bounding-box diagonal in one step.
  double convergence = 1e-7;
};

// Throws r3pm::Error (kInvalidArgument) naming the first setting out of range.
void ValidateSurfaceFitSettings(const SurfaceFitSettings& settings);

struct SurfaceFitInput {
  const Points& scan;                // scan unit; non-finite points are skipped
  const Eigen::Matrix4d& transform;  // the start: scan -> CAD frame, scan unit, rigid
  double scan_to_cad_scale = 1.0;    // CAD unit per scan unit
  double start_trim = 0;             // scan unit: the first trim (the registration's tolerance)
  double floor_trim = 0;             // scan unit: the last trim; the start if it is wider
  int threads = 1;
};

enum class SurfaceFitStatus {
  kRefined,        // the fit's pose
  kNotBetter,      // the fit's pose fits the surface worse at the floor: the start kept
  kPointSurface,   // the CAD model is a cloud, without faces to fit to: the start kept
  kTooFewInliers,  // too few scan points near the surface: the start kept
};
const char* ToString(SurfaceFitStatus status);  // "refined" | "not-better" | ...

struct SurfaceFitResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // scan -> CAD frame, scan unit
  SurfaceFitStatus status = SurfaceFitStatus::kRefined;
  bool refined = false;  // transform is the fit's, not the start
  int iterations = 0;
  Eigen::Index points = 0;  // the scan points that drove the fit
  double floor_trim = 0;    // the last trim, scan unit
  // Of the fit's points at the returned pose and at the start: those within
  // floor_trim of the surface and the RMS of their distances (scan unit).
  Eigen::Index inliers = 0, start_inliers = 0;
  double rms = 0, start_rms = 0;
};

// Never returns a pose that fits worse than the start: the fit's pose is taken
// only when its truncated cost at the floor (the mean of min(distance,
// floor)^2 over the fit's points) is not above the start's. Throws
// kInvalidArgument on bad settings or input (a scale or trim not positive and
// finite, a transform that is not finite and rigid); a cloud surface or a
// scan that misses it is no error (the status says so).
SurfaceFitResult FitToSurface(const SurfaceFitInput& input, const SurfaceDistance& surface,
                              const SurfaceFitSettings& settings = {});

}  // namespace r3pm
