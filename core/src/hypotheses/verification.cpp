#include "r3pm/hypotheses/verification.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/geometry/neighbourhood.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/pipeline/cad_library.h"

namespace r3pm {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// A scan fits a sensor's field of view from its frame's origin when 99 % of its
// points lie within this angle of the direction to its centroid (depth cameras
// see 40-90 degrees across; a scan in the part's own frame surrounds its origin).
constexpr double kMaxViewAngleDeg = 75.0;
constexpr double kViewInlierShare = 0.99;
// ... and no more than this share of its points lie behind others seen from
// there (flying pixels and noise do; a scan in another frame hides many).
constexpr double kMaxSelfHiddenShare = 0.05;
// Rendered images are capped (a pose that puts the part next to the sensor
// would otherwise ask for an image of any size); the pixel grows instead.
constexpr int64_t kMaxImagePixels = 1 << 20;
// tau from the noise: three sigma, capped at this share of the bounding-box diagonal.
constexpr double kNoiseSigmas = 3.0;
constexpr double kMaxTauShareOfDiagonal = 0.05;
// Surface met by the ray at more than 70 degrees from its normal is not
// expected in the scan (depth cameras lose such returns).
const float kMinFacingCos = static_cast<float>(std::cos(70.0 * std::numbers::pi / 180.0));
// Probes test every kProbeCadStride-th point of the CAD's visibility sample.
constexpr Eigen::Index kProbeCadStride = 4;

float Median(std::vector<float> values) {
  if (values.empty()) return 0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// A pose followed by the CAD's denormalization: the normalized scan into CAD
// units, where the dense CAD sample (the scan side's reference) lies.
struct InCadUnits {
  InCadUnits(const Eigen::Matrix4f& pose, const Similarity& n, double tau_normalized)
      : inverse_scale(static_cast<float>(1.0 / n.scale)),
        r(pose.topLeftCorner<3, 3>() * inverse_scale),
        t((pose.topRightCorner<3, 1>() - n.translation.cast<float>()) * inverse_scale),
        tau(static_cast<float>(tau_normalized / n.scale)) {}
  Eigen::Vector3f operator()(const Eigen::Vector3f& p) const { return r * p + t; }
  float inverse_scale;
  Eigen::Matrix3f r;
  Eigen::Vector3f t;
  float tau;  // CAD units
};

}  // namespace

ScanNoise EstimateScanNoise(const Points& scan, int samples, int neighbours) {
  if (scan.cols() <= neighbours) return {};
  return EstimateScanNoise(KdTree(scan), samples, neighbours);
}

ScanNoise EstimateScanNoise(const KdTree& tree, int samples, int neighbours) {
  ScanNoise noise;
  const Points& scan = tree.points();
  if (scan.cols() <= neighbours || samples < 1 || neighbours < 3) return noise;
  std::vector<float> sigma, spacing;
  const Eigen::Index stride = std::max<Eigen::Index>(1, scan.cols() / samples);
  for (Eigen::Index i = 0; i < scan.cols(); i += stride) {
    const std::vector<Neighbor> near = tree.KNearest(scan.col(i), neighbours + 1);
    spacing.push_back(std::sqrt(near[1].squared_distance));
    const Eigen::Matrix3f covariance =
        NeighbourhoodScatter(scan, near) / static_cast<float>(near.size());
    const float smallest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(covariance, Eigen::EigenvaluesOnly)
            .eigenvalues()(0);
    sigma.push_back(std::sqrt(std::max(0.0f, smallest)));
  }
  noise.sigma = Median(sigma);
  noise.spacing = Median(spacing);
  return noise;
}

Verifier::Verifier(const Points& scan, const CadModel& cad,
                   const std::optional<Eigen::Vector3f>& sensor, double requested_tau,
                   Eigen::Index probe_points)
    : cad_(cad),
      scan_(scan),
      probe_scan_(EvenlySpacedColumns(scan, probe_points)),
      scan_tree_(scan) {
  if (scan.cols() < 20 || !scan.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "Verifier: needs at least 20 finite scan points");
  if (!(requested_tau > 0) || !std::isfinite(requested_tau))
    throw Error(ErrorCode::kInvalidArgument, "Verifier: tolerance must be positive and finite");
  noise_ = EstimateScanNoise(scan_tree_);
  const double diagonal = cad.bounding_box_diagonal * cad.normalization.scale;
  tau_ = std::max(requested_tau,
                  std::min(kNoiseSigmas * noise_.sigma, kMaxTauShareOfDiagonal * diagonal));

  if (!sensor || !sensor->allFinite()) return;
  const Eigen::Vector3f centroid = scan_.rowwise().mean();
  View view;
  view.eye = *sensor;
  const Eigen::Vector3f to_centroid = centroid - view.eye;
  if (to_centroid.norm() <= 0) return;
  view.axis = to_centroid.normalized();
  const auto min_cos = static_cast<float>(std::cos(kMaxViewAngleDeg * std::numbers::pi / 180.0));
  Eigen::Index inside = 0;
  std::vector<float> ranges;
  for (Eigen::Index i = 0; i < scan_.cols(); ++i) {
    const Eigen::Vector3f d = scan_.col(i) - view.eye;
    const float r = d.norm();
    if (r > 0 && d.dot(view.axis) >= min_cos * r) ++inside;
    ranges.push_back(r);
  }
  if (static_cast<double>(inside) < kViewInlierShare * static_cast<double>(scan_.cols())) return;
  // Any two directions across the axis; the image need not be upright.
  view.right = view.axis.unitOrthogonal();
  view.down = view.axis.cross(view.right);
  viewpoint_ = view;
  const float range = Median(ranges);
  // Pixels wide enough that the scan and the CAD sample each cover a surface
  // facing the sensor without holes, so that what lies behind it stays hidden.
  const auto scan_pixel = static_cast<float>(2.0 * noise_.spacing / range);
  cad_pixel_ = std::max(2.0f * cad.fine_spacing / range, scan_pixel);
  scan_image_ = Render(scan_, std::max(scan_pixel, 1e-6f));
  // A scan taken from the viewpoint is a depth map from it: no point lies
  // behind another. Points of a scan in any other frame (a stitched or
  // transformed cloud) hide each other, and the origin then says nothing about
  // what the sensor saw.
  Eigen::Index hidden = 0;
  int x, y;
  float r;
  for (Eigen::Index i = 0; i < scan_.cols(); ++i)
    if (Project(scan_.col(i), scan_image_.pixel, x, y, r) &&
        r > At(scan_image_, x, y) + HiddenMargin(scan_image_, r))
      ++hidden;
  if (static_cast<double>(hidden) > kMaxSelfHiddenShare * static_cast<double>(scan_.cols()))
    viewpoint_.reset();
}

float Verifier::HiddenMargin(const RangeImage& image, float range) const {
  // tau plus the depth a face at 60 degrees to the ray spans across two pixels.
  return static_cast<float>(tau_) + 2.0f * image.pixel * range;
}

bool Verifier::Project(const Eigen::Vector3f& p, float pixel, int& x, int& y, float& range) const {
  const Eigen::Vector3f d = p - viewpoint_->eye;
  const float depth = d.dot(viewpoint_->axis);
  if (!(depth > 0)) return false;
  const float u = d.dot(viewpoint_->right) / depth / pixel,
              v = d.dot(viewpoint_->down) / depth / pixel;
  if (!(std::abs(u) < 1e7f && std::abs(v) < 1e7f)) return false;
  x = static_cast<int>(std::floor(u));
  y = static_cast<int>(std::floor(v));
  range = d.norm();
  return true;
}

Verifier::RangeImage Verifier::Render(const Points& points, float pixel) const {
  RangeImage image;
  image.pixel = pixel;
  for (int attempt = 0; attempt < 16; ++attempt) {
    int x_min = std::numeric_limits<int>::max(), y_min = x_min,
        x_max = std::numeric_limits<int>::min(), y_max = x_max;
    int x, y;
    float r;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      if (!Project(points.col(i), image.pixel, x, y, r)) continue;
      x_min = std::min(x_min, x), x_max = std::max(x_max, x);
      y_min = std::min(y_min, y), y_max = std::max(y_max, y);
    }
    if (x_min > x_max) return image;  // nothing in front of the sensor
    const int64_t width = int64_t{x_max} - x_min + 1, height = int64_t{y_max} - y_min + 1;
    if (width * height > kMaxImagePixels) {
      image.pixel *= 2;
      continue;
    }
    image.x0 = x_min, image.y0 = y_min;
    image.width = static_cast<int>(width), image.height = static_cast<int>(height);
    image.range.assign(static_cast<size_t>(width * height), kInf);
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      if (!Project(points.col(i), image.pixel, x, y, r)) continue;
      float& cell = image.range[static_cast<size_t>(y - image.y0) * image.width + (x - image.x0)];
      cell = std::min(cell, r);
    }
    return image;
  }
  return image;
}

float Verifier::At(const RangeImage& image, int x, int y) {
  x -= image.x0, y -= image.y0;
  if (x < 0 || y < 0 || x >= image.width || y >= image.height) return kInf;
  return image.range[static_cast<size_t>(y) * image.width + x];
}

float Verifier::NearestAround(const RangeImage& image, int x, int y) {
  float nearest = kInf;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) nearest = std::min(nearest, At(image, x + dx, y + dy));
  return nearest;
}

double Verifier::SeenShare(const Eigen::Matrix4f& pose, Detail detail, double& seen_through) const {
  // The CAD sample in the scan's frame, where the sensor is.
  const Eigen::Matrix3f r = pose.topLeftCorner<3, 3>().transpose();
  const Eigen::Vector3f t = -r * pose.topRightCorner<3, 1>();
  const Eigen::Index stride = detail == Detail::kProbe ? kProbeCadStride : 1;
  const Eigen::Index count = cad_.fine_points.cols() / stride;
  Points cad(3, count);
  Normals normals(3, count);
  for (Eigen::Index i = 0; i < count; ++i) {
    cad.col(i) = r * cad_.fine_points.col(i * stride) + t;
    normals.col(i) = r * cad_.fine_normals.col(i * stride);
  }
  const RangeImage cad_image =
      Render(cad, cad_pixel_ * static_cast<float>(std::sqrt(static_cast<double>(stride))));
  if (cad_image.range.empty()) {
    seen_through = 0;
    return 0;
  }
  const auto explain_radius = static_cast<float>(tau_ + noise_.spacing);
  const auto tau = static_cast<float>(tau_);
  Eigen::Index explained = 0, through = 0, unexplained = 0;
  int x, y, sx, sy;
  float range, scan_range;
  for (Eigen::Index i = 0; i < count; ++i) {
    const Eigen::Vector3f q = cad.col(i);
    if (!Project(q, cad_image.pixel, x, y, range)) continue;
    // Surface facing away, or met at a grazing angle, returns nothing to a depth camera.
    const float facing = normals.col(i).dot(q - viewpoint_->eye) / range;
    if (cad_.fine_normals_oriented && facing > 0) continue;
    if (std::abs(facing) < kMinFacingCos) continue;
    if (range > At(cad_image, x, y) + HiddenMargin(cad_image, range))
      continue;  // hidden by the part itself
    if (scan_tree_.AnyWithin(q, explain_radius)) {
      ++explained;
      continue;
    }
    if (!Project(q, scan_image_.pixel, sx, sy, scan_range)) continue;
    const float seen = NearestAround(scan_image_, sx, sy);
    if (seen < range - tau)
      continue;  // behind a nearer return: clutter or the part's own other side
    if (seen > range + tau && seen < kInf)
      ++through;
    else
      ++unexplained;
  }
  const Eigen::Index visible = explained + through + unexplained;
  seen_through = visible > 0 ? static_cast<double>(through) / static_cast<double>(visible) : 0;
  return visible > 0 ? static_cast<double>(explained) / static_cast<double>(visible) : 0;
}

double Verifier::ScanShare(const Eigen::Matrix4f& pose, Detail detail) const {
  const Points& scan = detail == Detail::kProbe ? probe_scan_ : scan_;
  const InCadUnits to_cad(pose, cad_.normalization, tau_);
  Eigen::Index inliers = 0;
  for (Eigen::Index i = 0; i < scan.cols(); ++i)
    inliers += cad_.evaluation_tree.AnyWithin(to_cad(scan.col(i)), to_cad.tau);
  return scan.cols() > 0 ? static_cast<double>(inliers) / static_cast<double>(scan.cols()) : 0;
}

double Verifier::TruncatedResidual(const Eigen::Matrix4f& pose) const {
  const InCadUnits to_cad(pose, cad_.normalization, tau_);
  const float cap = to_cad.tau * to_cad.tau;
  double sum = 0;
  for (Eigen::Index i = 0; i < scan_.cols(); ++i)
    sum += std::min(cad_.evaluation_tree.Nearest(to_cad(scan_.col(i))).squared_distance, cap) / cap;
  return scan_.cols() > 0 ? sum / static_cast<double>(scan_.cols()) : 1.0;
}

VerificationScore Verifier::Score(const Eigen::Matrix4f& pose, Detail detail) const {
  VerificationScore score;
  score.scan_share = ScanShare(pose, detail);
  if (!viewpoint_) {
    score.score = score.scan_share;
    return score;
  }
  score.visibility = true;
  score.seen_share = SeenShare(pose, detail, score.seen_through);
  score.score = std::sqrt(score.scan_share * score.seen_share);
  return score;
}

}  // namespace r3pm
