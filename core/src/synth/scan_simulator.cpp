// The scan pipeline: views -> line sweep -> depth noise -> density patches ->
// plane crop -> subsample -> outliers -> shuffle. Each stage draws from one Rng in
// a fixed order, so a seed reproduces the scan bit for bit.

#include "r3pm/synth/scan_simulator.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

constexpr int kMaxViewpoints = 16;

[[noreturn]] void BadSetting(const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument, "scan settings: " + what);
}

bool InRange(double value, double lo, double hi) {
  return value >= lo && value <= hi;
}

using Extent = MeshExtent;

Extent MeasureMesh(const TriangleMesh& mesh) {
  return MeasureMeshExtent(mesh);
}

// A camera on `direction` from the centre, framing the bounding sphere in the
// shorter image side, rolled at random about its axis.
PinholeView PlaceCamera(const Extent& extent, const Eigen::Vector3d& direction,
                        const ScanSettings& s, Rng& rng) {
  const double distance = rng.Uniform(s.distance_min, s.distance_max) * extent.radius;
  PinholeView view;
  view.position = extent.centre + distance * direction;
  view.forward = -direction;
  const Eigen::Vector3d helper =
      std::abs(direction.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d up0 = direction.cross(helper).normalized();
  const double roll = rng.Uniform(0.0, 6.283185307179586);
  view.up = Eigen::AngleAxisd(roll, direction) * up0;
  const double half_angle = std::asin(extent.radius / distance);
  view.focal_px = 0.5 * std::min(s.image_width, s.image_height) / std::tan(half_angle);
  view.width = s.image_width;
  view.height = s.image_height;
  return view;
}

std::vector<Eigen::Vector3d> ViewDirections(const ScanSettings& s, Rng& rng) {
  std::vector<Eigen::Vector3d> directions;
  if (!s.view_directions.empty()) {
    for (const auto& d : s.view_directions) directions.push_back(d.cast<double>().normalized());
    return directions;
  }
  for (int i = 0; i < s.viewpoints; ++i) directions.push_back(RandomUnitVector(rng));
  return directions;
}

// Surface points of every view, with Gaussian noise along each sensor ray.
std::vector<Eigen::Vector3f> CaptureViews(const TriangleMesh& mesh, const Extent& extent,
                                          const ScanSettings& s, Rng& rng) {
  std::vector<Eigen::Vector3f> points;
  const double sigma = s.noise_sigma * extent.radius;
  for (const Eigen::Vector3d& direction : ViewDirections(s, rng)) {
    const PinholeView view = PlaceCamera(extent, direction, s, rng);
    const int row_offset = static_cast<int>(rng.UniformInt(0, s.line_step - 1));
    const Points seen = CaptureView(mesh, view, s.line_step, row_offset, s.max_incidence_deg);
    for (Eigen::Index i = 0; i < seen.cols(); ++i) {
      Eigen::Vector3d p = seen.col(i).cast<double>();
      if (sigma > 0.0) p += (p - view.position).normalized() * rng.Normal(0.0, sigma);
      points.push_back(p.cast<float>());
    }
  }
  return points;
}

void DropDensityPatches(std::vector<Eigen::Vector3f>& points, const Extent& extent,
                        const ScanSettings& s, Rng& rng) {
  if (s.density_regions == 0 || points.empty()) return;
  std::vector<Eigen::Vector3f> centres;
  for (int i = 0; i < s.density_regions; ++i)
    centres.push_back(
        points[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(points.size()) - 1))]);
  const auto radius = static_cast<float>(s.density_region_radius * extent.radius);
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(points.size());
  for (const auto& p : points) {
    const bool in_patch = std::any_of(centres.begin(), centres.end(), [&](const auto& c) {
      return (p - c).squaredNorm() <= radius * radius;
    });
    if (!in_patch || rng.Uniform() >= s.density_drop) kept.push_back(p);
  }
  points = std::move(kept);
}

// Moves n randomly chosen elements to the front (partial Fisher-Yates).
template <typename T>
void ShuffleFront(std::vector<T>& items, size_t n, Rng& rng) {
  for (size_t i = 0; i < n && i + 1 < items.size(); ++i) {
    const auto j = static_cast<size_t>(
        rng.UniformInt(static_cast<int64_t>(i), static_cast<int64_t>(items.size()) - 1));
    std::swap(items[i], items[j]);
  }
}

}  // namespace

MeshExtent MeasureMeshExtent(const TriangleMesh& mesh) {
  MeshExtent extent;
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)).cast<double>();
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f)).cast<double>();
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f)).cast<double>();
    const double face_area = 0.5 * (b - a).cross(c - a).norm();
    extent.centre += face_area * (a + b + c) / 3.0;
    area += face_area;
  }
  if (!(area > 0.0))
    throw Error(ErrorCode::kFailedPrecondition, "scan mesh: has zero surface area");
  extent.centre /= area;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    for (int k = 0; k < 3; ++k)
      extent.radius =
          std::max(extent.radius,
                   (mesh.vertices.col(mesh.faces(k, f)).cast<double>() - extent.centre).norm());
  return extent;
}

Eigen::Vector3d RandomUnitVector(Rng& rng) {
  const double z = rng.Uniform(-1.0, 1.0);
  const double phi = rng.Uniform(0.0, 6.283185307179586);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

void ValidateScanMesh(const TriangleMesh& mesh) {
  if (mesh.empty()) throw Error(ErrorCode::kInvalidArgument, "scan mesh: has no faces");
  if (!mesh.vertices.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "scan mesh: a vertex has a NaN or infinite coordinate");
  if (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= mesh.vertices.cols())
    throw Error(ErrorCode::kInvalidArgument, "scan mesh: face index out of range [0, " +
                                                 std::to_string(mesh.vertices.cols()) + ")");
}

void ValidateScanSettings(const ScanSettings& s) {
  if (s.view_directions.empty() && (s.viewpoints < 1 || s.viewpoints > kMaxViewpoints))
    BadSetting("viewpoints must be in [1, 16], got " + std::to_string(s.viewpoints));
  if (s.view_directions.size() > kMaxViewpoints)
    BadSetting("at most 16 view_directions, got " + std::to_string(s.view_directions.size()));
  for (const auto& d : s.view_directions)
    if (!d.allFinite() || d.norm() == 0.0)
      BadSetting("view_directions must be finite and non-zero");
  if (!(s.distance_min > 1.05) || !std::isfinite(s.distance_min))
    BadSetting("distance_min must be finite and > 1.05 radii, got " +
               std::to_string(s.distance_min));
  if (!(s.distance_max >= s.distance_min) || !std::isfinite(s.distance_max))
    BadSetting("distance_max must be finite and >= distance_min, got " +
               std::to_string(s.distance_max));
  if (s.image_width < 8 || s.image_width > 4096 || s.image_height < 8 || s.image_height > 4096)
    BadSetting("image size must be in [8, 4096], got " + std::to_string(s.image_width) + " x " +
               std::to_string(s.image_height));
  if (s.line_step < 1 || s.line_step > s.image_height)
    BadSetting("line_step must be in [1, image_height], got " + std::to_string(s.line_step));
  if (!(s.max_incidence_deg > 0.0 && s.max_incidence_deg <= 90.0))
    BadSetting("max_incidence_deg must be in (0, 90], got " + std::to_string(s.max_incidence_deg));
  if (!InRange(s.noise_sigma, 0.0, 1.0))
    BadSetting("noise_sigma must be finite and in [0, 1] radii, got " +
               std::to_string(s.noise_sigma));
  if (s.density_regions < 0 || s.density_regions > 64)
    BadSetting("density_regions must be in [0, 64], got " + std::to_string(s.density_regions));
  if (!(s.density_region_radius > 0.0) || !std::isfinite(s.density_region_radius))
    BadSetting("density_region_radius must be finite and > 0, got " +
               std::to_string(s.density_region_radius));
  if (!InRange(s.density_drop, 0.0, 1.0))
    BadSetting("density_drop must be in [0, 1], got " + std::to_string(s.density_drop));
  if (!(s.keep_min > 0.0 && s.keep_min <= s.keep_max && s.keep_max <= 1.0))
    BadSetting("need 0 < keep_min <= keep_max <= 1, got keep_min " + std::to_string(s.keep_min) +
               ", keep_max " + std::to_string(s.keep_max));
  if (s.target_points < 0)
    BadSetting("target_points must be >= 0, got " + std::to_string(s.target_points));
  if (!InRange(s.outlier_fraction, 0.0, 0.5))
    BadSetting("outlier_fraction must be in [0, 0.5], got " + std::to_string(s.outlier_fraction));
  if (!(s.outlier_box_margin >= 0.0) || !std::isfinite(s.outlier_box_margin))
    BadSetting("outlier_box_margin must be finite and >= 0, got " +
               std::to_string(s.outlier_box_margin));
}

PointCloud SimulateScan(const TriangleMesh& mesh, const ScanSettings& settings, uint64_t seed) {
  ValidateScanMesh(mesh);
  ValidateScanSettings(settings);
  const Extent extent = MeasureMesh(mesh);
  Rng rng(seed);

  std::vector<Eigen::Vector3f> surface = CaptureViews(mesh, extent, settings, rng);
  DropDensityPatches(surface, extent, settings, rng);
  const double keep = rng.Uniform(settings.keep_min, settings.keep_max);
  if (keep < 1.0 && !surface.empty()) {
    Points block(3, static_cast<Eigen::Index>(surface.size()));
    for (size_t i = 0; i < surface.size(); ++i)
      block.col(static_cast<Eigen::Index>(i)) = surface[i];
    std::vector<Eigen::Vector3f> kept;
    for (const Eigen::Index i : PlaneCropIndices(block, keep, rng))
      kept.push_back(surface[static_cast<size_t>(i)]);
    surface = std::move(kept);
  }
  if (surface.empty())
    throw Error(ErrorCode::kFailedPrecondition,
                "SimulateScan: no surface point seen from any viewpoint");

  // Outliers are a fraction f of the final cloud: n_out / (n_surface + n_out) = f.
  const double f = settings.outlier_fraction;
  const auto available = static_cast<Eigen::Index>(surface.size());
  Eigen::Index surface_count = available;
  Eigen::Index outlier_count =
      static_cast<Eigen::Index>(std::llround(f / (1.0 - f) * static_cast<double>(available)));
  if (settings.target_points > 0) {
    const Eigen::Index target = settings.target_points;
    const Eigen::Index wanted_outliers = std::min(
        target - 1, static_cast<Eigen::Index>(std::llround(f * static_cast<double>(target))));
    if (available >= target - wanted_outliers) {
      surface_count = target - wanted_outliers;
      outlier_count = wanted_outliers;
    }
  }
  ShuffleFront(surface, static_cast<size_t>(surface_count), rng);
  surface.resize(static_cast<size_t>(surface_count));

  Eigen::Vector3f lo = mesh.vertices.rowwise().minCoeff();
  Eigen::Vector3f hi = mesh.vertices.rowwise().maxCoeff();
  const auto margin = static_cast<float>(settings.outlier_box_margin * extent.radius);
  lo.array() -= margin;
  hi.array() += margin;
  for (Eigen::Index i = 0; i < outlier_count; ++i) {
    Eigen::Vector3f p;
    for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(rng.Uniform(lo[k], hi[k]));
    surface.push_back(p);
  }
  ShuffleFront(surface, surface.size(), rng);

  PointCloud scan;
  scan.points.resize(3, static_cast<Eigen::Index>(surface.size()));
  for (size_t i = 0; i < surface.size(); ++i)
    scan.points.col(static_cast<Eigen::Index>(i)) = surface[i];
  return scan;
}

}  // namespace r3pm
