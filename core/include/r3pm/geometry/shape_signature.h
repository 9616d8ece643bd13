#pragma once
// Shape statistics that tell parts apart before any registration (identification,
// docs/ARCHITECTURE.md §2): cheap, rotation-invariant and comparable between a
// partial scan and a whole model. The scale is known (the scan is brought into
// the CAD unit), so sizes count.
//
// A scan sees one side of the part, so the model's statistics are kept per
// view: for directions spread over the sphere, the sample points a sensor there
// would see (a depth buffer; facing it within 75 deg), and of each such point's
// neighbours only those facing the sensor (the far face of a wall is in no
// scan). Per view:
//   - the robust widths (2nd-98th percentile spread) of the seen points along
//     their principal axes: the strongest statistic;
//   - histograms of the seen points' surface variation lambda_min / (lambda_0 +
//     lambda_1 + lambda_2) within a radius (0 on a plane, larger on edges,
//     holes and thin walls), at radii of about 5, 10 and 20 % of the model's
//     diagonal. The radii lie on one ladder of sqrt(2) steps in absolute units,
//     so that a scan computes its statistics once per rung for every model that
//     uses the rung; neighbours come from a voxel grid of a quarter of the
//     radius on both sides, so a dense CAD sample and a sparser scan are
//     measured alike.
// A scan is compared with the view it resembles most. Models given as clouds
// without outward normals count every neighbour (their statistics then fit
// one-sided scans of thin walls less well).

#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

inline constexpr int kShapeBins = 8;  // histogram bins per rung, over sqrt(3 x variation)

// Radius of ladder rung `rung`: 2^(rung / 2) length units.
double ShapeRungRadius(int rung);

struct ShapeSignature {
  std::vector<int> rungs;  // ascending
  // One column per view: for each rung, the histogram (kShapeBins rows, summing
  // to 1) of the seen points' surface variation.
  Eigen::MatrixXf histograms;
  // Per view: robust widths (2nd-98th percentile spread) of the seen points
  // along their principal axes, largest first, in the model's units.
  Eigen::Matrix3Xf widths;
  bool empty() const { return histograms.cols() == 0; }
};

// `surface`: a dense sample of the whole model; `sample`: the points the
// statistics are taken at (a few thousand, spread evenly) with their `normals`
// (pointing out when `oriented`, else of either sign); `diagonal`: the model's
// bounding-box diagonal. All in the model's units. An empty signature when the
// inputs are too small to measure (fewer than 64 points).
ShapeSignature ComputeShapeSignature(const PointCloud& surface, const Points& sample,
                                     const Normals& normals, bool oriented, float diagonal);

// The scan's side of the comparison, computed once per identification.
class ScanShape {
 public:
  // `scan`: finite points in the models' unit; statistics at `rungs` (the union
  // of the models' it will be compared with). Deterministic for a seed.
  ScanShape(const Points& scan, const std::vector<int>& rungs, uint64_t seed = 0);

  // A robust lower bound of the scan's diameter: the largest 2nd-98th
  // percentile spread over a fixed set of directions. A part whose diagonal is
  // clearly smaller cannot have produced the scan.
  float extent() const { return extent_; }

  // Smaller is likelier: over the model's views, the least sum of the
  // histogram distance (mean L1 over the rungs both measured, in [0, 2]) and 4
  // x the widths' mismatch (mean |log| ratio). Rungs below 10 x the scan's
  // noise are not measured. Infinite when no rung is comparable.
  double Distance(const ShapeSignature& model) const;

 private:
  struct Rung {
    int rung = 0;
    bool measured = false;  // enough points with neighbours at this radius
    Eigen::VectorXf histogram;
  };
  std::vector<Rung> rungs_;
  Eigen::Vector3f widths_ = Eigen::Vector3f::Zero();
  float extent_ = 0;
};

}  // namespace r3pm
