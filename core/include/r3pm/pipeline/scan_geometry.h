#pragma once
// The scan's geometry checked at the door of the pipeline (docs/ARCHITECTURE.md §2,
// step 1): a scan that no stage can work with is refused with a message that names
// the problem in the scan's own units, before any stage, PCL or an Eigen
// decomposition sees it. Huge coordinates would overflow the float arithmetic of
// the KD-trees and GICP; a cloud that is one point or a line has no pose to find.

#include "r3pm/common/types.h"

namespace r3pm {

// Where the scan lies and how it spreads, in the CAD model's normalized frame
// (the unit sphere around its centroid), in double precision.
struct ScanGeometry {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();  // principal standard deviations, descending
  double farthest_from_centroid = 0.0;
  double farthest_from_cad = 0.0;  // largest distance from the CAD centroid (only when not centred)
};

struct ScanGeometryLimits {
  double max_span = 1e3;       // no point further than this many CAD radii from the scan's centroid
  double max_offset = 1e3;     // nor, under an initial guess, from the CAD model
  double min_spread = 1e-3;    // largest principal spread, in CAD radii
  double min_flatness = 1e-3;  // second principal spread over the largest: a line has none
  double max_origin_ratio = 1e5;  // coordinates over spread: float's 24 bits keep the shape
};

// `scan`: finite points in scan units; `to_normalized`: the similarity from scan
// units to the normalized CAD frame (its scale is one over the CAD model's
// radius in scan units); `centred`: the scan will be centroid-aligned (no
// initial guess). Throws r3pm::Error (kInvalidArgument) naming the first problem.
ScanGeometry CheckScanGeometry(const Points& scan, const Eigen::Matrix4d& to_normalized,
                               bool centred, const ScanGeometryLimits& limits = {});

}  // namespace r3pm
