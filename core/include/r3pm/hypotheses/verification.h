#pragma once
// The verification score (docs/ARCHITECTURE.md §2, step 4): how well a pose
// explains the scan, from both sides. A one-sided fitness cannot tell a part
// turned end for end from the right pose when the scan sees only one side:
// the scan lies on the part's surface either way. What differs is what the
// sensor would have seen: under the wrong pose, CAD surface lies between the
// sensor and the scan's returns (it would have been seen, and was seen through)
// or where the scan has no return. The score therefore combines
//   scan share: the scan points within tau of the CAD surface, and
//   seen share: of the CAD surface a sensor at the scan's viewpoint would see
//               (self-occlusion by a depth buffer of the CAD sample), the share
//               the scan explains (a scan point within tau); surface hidden
//               behind a nearer return (clutter) is left out,
// as their geometric mean. Without a usable viewpoint (a scan that does not fit
// in a sensor's field of view from its frame's origin, or is not a depth map
// seen from there) the score is the scan share.
//
// tau adapts to the scan: the requested tolerance, or three times the scan's
// measured noise (EstimateScanNoise) when that is larger, up to 5 % of the
// part's bounding-box diagonal.

#include <optional>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

struct CadModel;

struct VerificationScore {
  double score = 0;         // sqrt(scan_share * seen_share), or scan_share without a viewpoint
  double scan_share = 0;    // of the scan points, within tau of the CAD surface
  double seen_share = 0;    // of the CAD surface the sensor would see, explained by the scan
  double seen_through = 0;  // of that surface, where the sensor's return lies beyond it
  bool visibility = false;  // whether the seen share was computed (a usable viewpoint)
};

struct ScanNoise {
  double sigma = 0;    // median distance of a point from the plane of its neighbours
  double spacing = 0;  // median distance to the nearest other point
};

// The scan's noise and spacing from `samples` points (evenly strided), each
// against a plane fitted to its `neighbours` nearest (a curved or edge
// neighbourhood counts as noise; the median keeps the flat majority). Needs at
// least neighbours + 1 points; zeros otherwise.
ScanNoise EstimateScanNoise(const Points& scan, int samples = 128, int neighbours = 12);
// The same on a tree already built over the scan.
ScanNoise EstimateScanNoise(const KdTree& scan, int samples = 128, int neighbours = 12);

// Scores poses of one scan against one CAD model. Frames: `scan` and `sensor`
// in the normalized scan frame, poses map it into the CAD model's normalized
// frame, `tau` in normalized units. Built once per request; Score is const and
// cheap (a probe scores about probe_points scan points and a quarter of the
// CAD's visibility sample).
class Verifier {
 public:
  // `scan`: at least 20 finite points; probes score `probe_points` of them
  // (evenly strided). `requested_tau` > 0.
  Verifier(const Points& scan, const CadModel& cad, const std::optional<Eigen::Vector3f>& sensor,
           double requested_tau, Eigen::Index probe_points);

  enum class Detail { kProbe, kFull };
  VerificationScore Score(const Eigen::Matrix4f& pose, Detail detail) const;
  // Score's scan share alone: what ranks many candidate poses cheaply.
  double ScanShare(const Eigen::Matrix4f& pose, Detail detail) const;
  // Mean over the scan of min(d^2, tau^2) / tau^2, d the distance to the CAD
  // sample (MSAC's cost): 0 for a perfect fit, 1 for no point within tau. It
  // tells apart two poses whose shares within tau tie: the one the scan lies
  // closer on.
  double TruncatedResidual(const Eigen::Matrix4f& pose) const;

  double tau() const { return tau_; }
  const ScanNoise& noise() const { return noise_; }
  bool has_viewpoint() const { return viewpoint_.has_value(); }

 private:
  // A depth buffer over directions from the viewpoint: a pinhole image whose
  // pixels hold the smallest range that fell into them.
  struct RangeImage {
    float pixel = 0;  // tangent-plane units per pixel
    int x0 = 0, y0 = 0, width = 0, height = 0;
    std::vector<float> range;  // +inf where nothing fell
  };
  struct View {
    Eigen::Vector3f eye, axis, right, down;  // normalized scan frame
  };
  // Pixel and range of `p` seen from the viewpoint; false behind the sensor.
  bool Project(const Eigen::Vector3f& p, float pixel, int& x, int& y, float& range) const;
  RangeImage Render(const Points& points, float pixel) const;
  static float At(const RangeImage& image, int x, int y);
  // The smallest range in the 3x3 pixels around (x, y).
  static float NearestAround(const RangeImage& image, int x, int y);
  // How far beyond the nearest range of its pixel a point is hidden.
  float HiddenMargin(const RangeImage& image, float range) const;
  double SeenShare(const Eigen::Matrix4f& pose, Detail detail, double& seen_through) const;

  const CadModel& cad_;
  Points scan_;
  Points probe_scan_;  // strided subset
  KdTree scan_tree_;
  double tau_ = 0;
  ScanNoise noise_;
  std::optional<View> viewpoint_;
  RangeImage scan_image_;
  float cad_pixel_ = 0;
};

}  // namespace r3pm
