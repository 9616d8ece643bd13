#include "r3pm/inspection/inspection.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/common/units.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/pipeline/cad_library.h"

namespace r3pm {
namespace {

// The default bands and tolerance, in millimetres (InspectionSettings).
constexpr double kDefaultBandsMm[] = {0.1, 0.3, 1.0};
constexpr double kDefaultToleranceMm = 0.3;
// Strided scan points whose nearest-neighbour distance gives the scan's spacing.
constexpr Eigen::Index kSpacingSamples = 2000;

std::string Format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void Require(bool ok, const std::string& what) {
  if (!ok) throw Error(ErrorCode::kInvalidArgument, "inspection: " + what);
}

// Linear interpolation between the two nearest ranks of sorted values.
double Percentile(const std::vector<double>& sorted, double q) {
  const double position = q * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

DeviationStatistics Statistics(std::vector<double> values) {
  DeviationStatistics out;
  if (values.empty()) return out;
  double sum = 0;
  for (double v : values) sum += v;
  const auto n = static_cast<double>(values.size());
  out.mean = sum / n;
  double squares = 0;
  for (double v : values) squares += (v - out.mean) * (v - out.mean);
  out.std = std::sqrt(squares / n);
  std::sort(values.begin(), values.end());
  out.min = values.front();
  out.max = values.back();
  out.p50 = Percentile(values, 0.50);
  out.p90 = Percentile(values, 0.90);
  out.p95 = Percentile(values, 0.95);
  out.p99 = Percentile(values, 0.99);
  return out;
}

// Median distance from a point to its nearest other point, over up to
// kSpacingSamples evenly strided points of the tree (its units).
double MedianSpacing(const KdTree& tree) {
  const Points& points = tree.points();
  if (points.cols() < 2) return 0;
  const Eigen::Index stride = std::max<Eigen::Index>(1, points.cols() / kSpacingSamples);
  std::vector<double> spacing;
  spacing.reserve(static_cast<size_t>(points.cols() / stride + 1));
  for (Eigen::Index i = 0; i < points.cols(); i += stride)
    spacing.push_back(std::sqrt(tree.KNearest(points.col(i), 2).back().squared_distance));
  std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
  return spacing[spacing.size() / 2];
}

}  // namespace

void ValidateInspectionSettings(const InspectionSettings& settings) {
  const std::vector<double>& bands = settings.bands;
  for (size_t i = 0; i < bands.size(); ++i) {
    const std::string name = "bands[" + std::to_string(i) + "]";
    Require(std::isfinite(bands[i]) && bands[i] > 0,
            name + " must be a positive finite half-width, got " + Format(bands[i]));
    if (i > 0)
      Require(bands[i] > bands[i - 1], name + " (" + Format(bands[i]) +
                                           ") must be larger than bands[" + std::to_string(i - 1) +
                                           "] (" + Format(bands[i - 1]) +
                                           "): the bands must be strictly increasing");
  }
  if (settings.tolerance)
    Require(std::isfinite(*settings.tolerance) && *settings.tolerance > 0,
            "tolerance must be a positive finite distance, got " + Format(*settings.tolerance));
  if (settings.max_deviation)
    Require(
        std::isfinite(*settings.max_deviation) && *settings.max_deviation > 0,
        "max_deviation must be a positive finite distance, got " + Format(*settings.max_deviation));
}

double InspectionTolerance(const InspectionSettings& settings, LengthUnit cad_unit,
                           double scan_to_cad_scale) {
  const double millimetre = UnitScale(LengthUnit::kMillimetre, cad_unit) / scan_to_cad_scale;
  return settings.tolerance.value_or(kDefaultToleranceMm * millimetre);
}

InspectionReport Inspect(const InspectionInput& input, const CadModel& cad,
                         const InspectionSettings& settings) {
  ValidateInspectionSettings(settings);
  if (cad.surface == nullptr)
    throw Error(ErrorCode::kFailedPrecondition,
                "CAD model '" + cad.id + "' has no surface to inspect against (built without one)");
  const double s = input.scan_to_cad_scale;
  Require(std::isfinite(s) && s > 0,
          "scan_to_cad_scale must be positive and finite, got " + Format(s));
  Require(input.transform.allFinite(), "the transform has non-finite entries");
  Require(std::isfinite(input.registration_tolerance) && input.registration_tolerance >= 0,
          "the registration tolerance must be finite and not negative, got " +
              Format(input.registration_tolerance));
  Require(std::isfinite(input.scan_spacing) && input.scan_spacing >= 0,
          "the scan spacing must be finite and not negative, got " + Format(input.scan_spacing));
  const int threads = std::max(1, input.threads);
  const SurfaceDistance& surface = *cad.surface;

  InspectionReport report;
  report.reference = surface.kind();
  const double millimetre = UnitScale(LengthUnit::kMillimetre, cad.unit) / s;  // in scan units
  std::vector<double> limits = settings.bands;
  if (limits.empty())
    for (double mm : kDefaultBandsMm) limits.push_back(mm * millimetre);
  report.tolerance = InspectionTolerance(settings, cad.unit, s);
  report.max_deviation =
      settings.max_deviation.value_or(std::max(3 * limits.back(), input.registration_tolerance));

  // Finite points into the CAD frame, in CAD units (in double: far-out scans
  // keep their shape, as in the registrar).
  const Points& scan = input.scan;
  std::vector<Eigen::Index> finite;
  finite.reserve(static_cast<size_t>(scan.cols()));
  for (Eigen::Index i = 0; i < scan.cols(); ++i)
    if (scan.col(i).allFinite()) finite.push_back(i);
  const Eigen::Matrix3d rotation = s * input.transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = s * input.transform.topRightCorner<3, 1>();
  Points in_cad(3, static_cast<Eigen::Index>(finite.size()));
  for (size_t k = 0; k < finite.size(); ++k)
    in_cad.col(static_cast<Eigen::Index>(k)) =
        (rotation * scan.col(finite[k]).cast<double>() + translation).cast<float>();
  const std::vector<float> distances = surface.Distances(in_cad, threads);

  if (settings.per_point)
    report.deviations.assign(static_cast<size_t>(scan.cols()),
                             std::numeric_limits<float>::quiet_NaN());
  std::vector<double> inspected;
  std::vector<Eigen::Index> inspected_columns;
  inspected.reserve(finite.size());
  inspected_columns.reserve(finite.size());
  for (size_t k = 0; k < finite.size(); ++k) {
    const double deviation = distances[k] / s;
    if (settings.per_point) report.deviations[static_cast<size_t>(finite[k])] = deviation;
    if (std::abs(deviation) <= report.max_deviation) {
      inspected.push_back(deviation);
      inspected_columns.push_back(static_cast<Eigen::Index>(k));
    } else {
      ++report.unrelated;
    }
  }
  report.inspected = inspected.size();
  for (double limit : limits) {
    BandShare band;
    band.limit = limit;
    for (double d : inspected) band.points += std::abs(d) <= limit;
    band.share = inspected.empty() ? 0.0 : static_cast<double>(band.points) / inspected.size();
    report.bands.push_back(band);
  }
  for (double d : inspected) report.out_of_tolerance += std::abs(d) > report.tolerance;

  // Coverage: CAD sample points with an inspected scan point within the radius.
  Points inspected_points(3, static_cast<Eigen::Index>(inspected_columns.size()));
  for (size_t k = 0; k < inspected_columns.size(); ++k)
    inspected_points.col(static_cast<Eigen::Index>(k)) = in_cad.col(inspected_columns[k]);
  const KdTree tree(std::move(inspected_points));
  const double spacing = input.scan_spacing > 0 ? input.scan_spacing : MedianSpacing(tree) / s;
  report.coverage_radius = input.registration_tolerance + spacing;
  const Points& samples = cad.evaluation_points;
  if (tree.size() > 0 && samples.cols() > 0) {
    const auto radius = static_cast<float>(report.coverage_radius * s);
    std::atomic<Eigen::Index> covered{0};
    ParallelFor(samples.cols(), threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
      Eigen::Index count = 0;
      for (std::ptrdiff_t i = begin; i < end; ++i) count += tree.AnyWithin(samples.col(i), radius);
      covered += count;
    });
    report.coverage = static_cast<double>(covered.load()) / static_cast<double>(samples.cols());
  }
  report.deviation = Statistics(std::move(inspected));
  return report;
}

}  // namespace r3pm
