#include "bench/inspection_check.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm::bench {
namespace {

using Json = nlohmann::ordered_json;

// Draw streams of one part's scan: the same views and pose for every defect of
// a seed, so a good part and its defective twins are scanned alike.
constexpr uint64_t kViewSalt = 0x5CA7ULL;
constexpr uint64_t kScanSalt = 0x5CA8ULL;

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A station's scan of the part lying on its fixture: views from above, all
// around it, at 40-70 degrees elevation.
PointCloud ScanFromAbove(const TriangleMesh& mesh, uint64_t seed,
                         const InspectionCheckSettings& settings) {
  Rng rng(seed ^ kViewSalt);
  ScanSettings scan;
  scan.view_directions.clear();
  const double start = rng.Uniform(0.0, 2.0 * std::numbers::pi);
  for (int k = 0; k < settings.views; ++k) {
    const double azimuth = start + 2.0 * std::numbers::pi * k / settings.views;
    const double elevation = rng.Uniform(40.0, 70.0) * std::numbers::pi / 180.0;
    scan.view_directions.emplace_back(static_cast<float>(std::cos(elevation) * std::cos(azimuth)),
                                      static_cast<float>(std::cos(elevation) * std::sin(azimuth)),
                                      static_cast<float>(std::sin(elevation)));
  }
  scan.image_width = settings.image_width;
  scan.image_height = settings.image_height;
  scan.noise_sigma = settings.noise_mm / MeasureMeshExtent(mesh).radius;
  return SimulateScan(mesh, scan, seed ^ kScanSalt);
}

// Part frame -> the scan's frame: P2's turn (each Euler angle in [0, max]) and a
// shift of up to half the part's radius along each axis.
Eigen::Matrix4d ScanPose(uint64_t seed, double max_rotation_deg, double radius) {
  Rng rng(seed ^ kViewSalt ^ kScanSalt);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  const double x = rng.Uniform(0.0, max_rotation_deg), y = rng.Uniform(0.0, max_rotation_deg),
               z = rng.Uniform(0.0, max_rotation_deg);
  pose.topLeftCorner<3, 3>() = EulerRotation(x, y, z);
  for (int k = 0; k < 3; ++k) pose(k, 3) = rng.Uniform(-0.5, 0.5) * radius;
  return pose;
}

struct ZoneShares {
  Eigen::Index defect = 0, border = 0, other = 0;
  double defect_out = 0, other_out = 0, defect_median = 0;
};

// Out of tolerance: |deviation| beyond it, or none measured (not finite).
ZoneShares Shares(const std::vector<DefectZone>& zones, const std::vector<float>& deviations,
                  double tolerance) {
  ZoneShares s;
  Eigen::Index defect_out = 0, other_out = 0;
  std::vector<double> defect_deviations;
  for (size_t i = 0; i < zones.size(); ++i) {
    const double d = std::abs(static_cast<double>(deviations[i]));
    const bool out = !(d <= tolerance);
    switch (zones[i]) {
      case DefectZone::kDefect:
        ++s.defect, defect_out += out;
        defect_deviations.push_back(std::isfinite(d) ? d : 1e9);
        break;
      case DefectZone::kBorder:
        ++s.border;
        break;
      case DefectZone::kNominal:
        ++s.other, other_out += out;
        break;
    }
  }
  const auto share = [](Eigen::Index n, Eigen::Index of) {
    return of > 0 ? static_cast<double>(n) / static_cast<double>(of) : 0.0;
  };
  s.defect_out = share(defect_out, s.defect);
  s.other_out = share(other_out, s.other);
  s.defect_median = Median(std::move(defect_deviations));
  return s;
}

std::string Percent(double share) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * share << " %";
  return s.str();
}

std::string Fixed(double value, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << value;
  return s.str();
}

// What keeps the shares of one pose from passing.
std::vector<std::string> ShareFailures(PartDefect defect, Eigen::Index defect_points,
                                       const ZoneShares& shares,
                                       const InspectionCheckSettings& settings) {
  std::vector<std::string> failures;
  if (defect == PartDefect::kNone) {
    if (shares.other_out > settings.max_good_out)
      failures.push_back(Percent(shares.other_out) + " out");
    return failures;
  }
  if (defect_points < settings.min_defect_points)
    failures.push_back("the scan saw " + std::to_string(defect_points) + " defect points");
  else if (shares.defect_out < settings.min_defect_out)
    failures.push_back("defect zone " + Percent(shares.defect_out) + " out");
  if (shares.other_out > settings.max_other_out)
    failures.push_back("other points " + Percent(shares.other_out) + " out");
  return failures;
}

void Validate(const InspectionCheckSettings& s) {
  const auto check = [](bool ok, const std::string& what) {
    if (!ok) throw Error(ErrorCode::kInvalidArgument, "inspection check: " + what);
  };
  check(!s.defects.empty(), "no defects asked for");
  check(s.parts >= 1, "parts must be at least 1");
  check(s.tolerance > 0 && std::isfinite(s.tolerance), "tolerance must be positive");
  check(s.noise_mm >= 0 && std::isfinite(s.noise_mm), "noise_mm must be >= 0");
  check(s.views >= 1 && s.views <= 16, "views must lie in [1, 16]");
  for (const double share : {s.min_defect_out, s.max_other_out, s.max_good_out})
    check(share >= 0 && share <= 1, "pass shares must lie in [0, 1]");
  ValidatePartDefectSettings(s.part);
}

InspectionCase RunCase(PartDefect defect, uint64_t seed, const InspectionCheckSettings& settings,
                       const Registrar& registrar, const R3pmNet* net, NetWorkspace& workspace) {
  const DefectivePart part = MakeDefectivePart(defect, seed, settings.part);
  InspectionCase c;
  c.defect = defect;
  c.seed = seed;
  c.description = part.description;
  CadLibrarySettings cad_settings;
  cad_settings.threads = settings.build_threads;
  const std::shared_ptr<const CadModel> cad =
      CadLibrary::BuildModel("part-" + std::to_string(seed), part.nominal, net, cad_settings);

  const PointCloud in_part_frame = ScanFromAbove(part.made, seed, settings);
  const Eigen::Matrix4d pose =
      ScanPose(seed, settings.max_rotation_deg, MeasureMeshExtent(part.nominal).radius);
  const Eigen::Matrix4d truth = InverseRigid(pose);  // scan -> CAD
  PointCloud scan;
  scan.points = TransformPoints(pose, in_part_frame.points);
  c.points = scan.size();
  std::vector<DefectZone> zones(static_cast<size_t>(scan.size()));
  for (Eigen::Index i = 0; i < scan.size(); ++i)
    zones[static_cast<size_t>(i)] = part.zone(in_part_frame.points.col(i).cast<double>());

  InspectionSettings inspection;
  inspection.tolerance = settings.tolerance;
  inspection.per_point = true;
  RegistrationOptions options = settings.registration;
  options.inspection = inspection;
  // At the true pose, with the registration's default tolerance (for the coverage).
  const InspectionInput at_truth{
      .scan = scan.points,
      .transform = truth,
      .registration_tolerance = options.tolerance.value_or(0.01 * cad->bounding_box_diagonal),
      .threads = options.threads};
  const ZoneShares true_pose =
      Shares(zones, Inspect(at_truth, *cad, inspection).deviations, settings.tolerance);
  c.defect_points = true_pose.defect;
  c.border_points = true_pose.border;
  c.other_points = true_pose.other;
  c.truth_defect_out = true_pose.defect_out;
  c.truth_other_out = true_pose.other_out;
  c.truth_pass = ShareFailures(defect, c.defect_points, true_pose, settings).empty();

  RegistrationResult r;
  try {
    r = registrar.Register(scan, *cad, options, &workspace);
  } catch (const Error& e) {
    c.error = e.what();
    c.failure = "registration failed";
    return c;
  }
  c.verdict = ToString(r.verdict.status);
  c.score = r.verdict.score;
  c.register_ms = r.times.total_ms;
  c.inspect_ms = r.times.inspect_ms;
  c.coverage = r.inspection->coverage;
  c.rre_deg = RotationErrorDeg(truth.topLeftCorner<3, 3>(), r.transform.topLeftCorner<3, 3>());
  const Points displacement =
      TransformPoints(r.transform, scan.points) - TransformPoints(truth, scan.points);
  c.pose_error_mm = std::sqrt(displacement.colwise().squaredNorm().mean());

  const ZoneShares registered = Shares(zones, r.inspection->deviations, settings.tolerance);
  c.defect_out = registered.defect_out;
  c.other_out = registered.other_out;
  c.defect_median_mm = registered.defect_median;

  std::vector<std::string> failures;
  if (r.verdict.status != VerdictStatus::kAligned) failures.push_back("verdict " + c.verdict);
  const std::vector<std::string> registered_failures =
      ShareFailures(defect, c.defect_points, registered, settings);
  failures.insert(failures.end(), registered_failures.begin(), registered_failures.end());
  c.pass = failures.empty();
  for (size_t i = 0; i < failures.size(); ++i) c.failure += (i ? "; " : "") + failures[i];
  return c;
}

}  // namespace

InspectionCheckReport RunInspectionCheck(const InspectionCheckSettings& settings,
                                         const Registrar& registrar, const R3pmNet* net) {
  Validate(settings);
  const Stopwatch wall;
  InspectionCheckReport report;
  NetWorkspace workspace;
  for (const PartDefect defect : settings.defects) {
    InspectionDefectSummary s;
    s.defect = defect;
    std::vector<double> defect_out, other_out, coverage, pose_error;
    for (int i = 0; i < settings.parts; ++i) {
      const InspectionCase c = RunCase(defect, settings.first_seed + static_cast<uint64_t>(i),
                                       settings, registrar, net, workspace);
      ++s.cases;
      s.passed += c.pass;
      s.truth_passed += c.truth_pass;
      s.aligned += c.verdict == ToString(VerdictStatus::kAligned);
      s.truth_other_out_max = std::max(s.truth_other_out_max, c.truth_other_out);
      if (c.error.empty()) {
        defect_out.push_back(c.defect_out);
        other_out.push_back(c.other_out);
        coverage.push_back(c.coverage);
        pose_error.push_back(c.pose_error_mm);
      }
      std::cerr << "  " << ToString(defect) << " part " << c.seed << ": "
                << (c.pass ? "pass" : "FAIL (" + c.failure + ")") << "\n";
      report.cases.push_back(c);
    }
    if (!defect_out.empty()) {
      s.defect_out_min = *std::min_element(defect_out.begin(), defect_out.end());
      s.other_out_max = *std::max_element(other_out.begin(), other_out.end());
    }
    s.defect_out_median = Median(defect_out);
    s.other_out_median = Median(other_out);
    s.coverage_median = Median(coverage);
    s.pose_error_mm_median = Median(pose_error);
    report.passed += s.passed;
    report.truth_passed += s.truth_passed;
    report.defects.push_back(s);
  }
  report.wall_s = wall.ElapsedMs() / 1000.0;
  return report;
}

std::string ToMarkdown(const InspectionCheckReport& report, const InspectionCheckSettings& settings,
                       const std::string& command) {
  std::ostringstream out;
  out << "# r3pm-bench inspection\n\n`" << command << "`\n\n"
      << "Tolerance ±" << Fixed(settings.tolerance, 2) << " mm. Scans: " << settings.views
      << " views from above, " << settings.image_width << " x " << settings.image_height
      << " px, noise σ " << Fixed(settings.noise_mm, 3) << " mm, turned up to "
      << Fixed(settings.max_rotation_deg, 0) << "° and registered. Defects: face "
      << Fixed(settings.part.face_shift, 2) << " mm proud, hole missing, tab bent "
      << Fixed(settings.part.bend_deg, 2) << "°; defect zones where the surface moved ≥ "
      << Fixed(settings.part.zone_depth, 2) << " mm. Pass: aligned, defect zone ≥ "
      << Percent(settings.min_defect_out) << " out, other points ≤ "
      << Percent(settings.max_other_out) << " out (good parts ≤ " << Percent(settings.max_good_out)
      << ").\n\n"
      << "| defect | passed | passed at the true pose | aligned | defect zone out: min / median | "
         "other out: median / max | other out at the true pose: max | coverage median | pose "
         "error median |\n"
      << "|---|---|---|---|---|---|---|---|---|\n";
  for (const InspectionDefectSummary& s : report.defects)
    out << "| " << ToString(s.defect) << " | " << s.passed << " / " << s.cases << " | "
        << s.truth_passed << " / " << s.cases << " | " << s.aligned << " | "
        << (s.defect == PartDefect::kNone
                ? std::string("—")
                : Percent(s.defect_out_min) + " / " + Percent(s.defect_out_median))
        << " | " << Percent(s.other_out_median) << " / " << Percent(s.other_out_max) << " | "
        << Percent(s.truth_other_out_max) << " | " << Percent(s.coverage_median) << " | "
        << Fixed(s.pose_error_mm_median, 3) << " mm |\n";
  out << "\n| defect | part | what | points | defect zone | defect out (median mm) | other out | "
         "border | at the true pose: defect / other out | verdict (score) | RRE ° / pose error "
         "mm | coverage | pass |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const InspectionCase& c : report.cases) {
    out << "| " << ToString(c.defect) << " | " << c.seed << " | " << c.description << " | "
        << c.points << " | ";
    if (!c.error.empty()) {
      out << c.defect_points << " | — | — | " << c.border_points << " | "
          << Percent(c.truth_defect_out) << " / " << Percent(c.truth_other_out)
          << " | error: " << c.error << " | — | — | fail |\n";
      continue;
    }
    out << c.defect_points << " | " << Percent(c.defect_out) << " (" << Fixed(c.defect_median_mm, 2)
        << ") | " << Percent(c.other_out) << " | " << c.border_points << " | "
        << Percent(c.truth_defect_out) << " / " << Percent(c.truth_other_out) << " | " << c.verdict
        << " (" << Fixed(c.score, 3) << ") | " << Fixed(c.rre_deg, 3) << " / "
        << Fixed(c.pose_error_mm, 3) << " | " << Percent(c.coverage) << " | "
        << (c.pass ? "pass" : "fail: " + c.failure) << " |\n";
  }
  out << "\n"
      << report.passed << " of " << report.cases.size() << " cases passed (" << report.truth_passed
      << " at the true pose) in " << Fixed(report.wall_s, 1)
      << " s. \"border\": points where the deviation ramps up to the defect's, left out of both "
         "shares.\n";
  return out.str();
}

nlohmann::ordered_json ToJson(const InspectionCheckReport& report,
                              const InspectionCheckSettings& settings, const std::string& command) {
  Json j = {{"protocol", "inspection"},
            {"command", command},
            {"tolerance_mm", settings.tolerance},
            {"noise_mm", settings.noise_mm},
            {"views", settings.views},
            {"face_shift_mm", settings.part.face_shift},
            {"bend_deg", settings.part.bend_deg},
            {"zone_depth_mm", settings.part.zone_depth},
            {"passed", report.passed},
            {"truth_passed", report.truth_passed},
            {"cases", report.cases.size()},
            {"wall_s", report.wall_s}};
  Json& defects = j["defects"] = Json::array();
  for (const InspectionDefectSummary& s : report.defects)
    defects.push_back({{"defect", ToString(s.defect)},
                       {"cases", s.cases},
                       {"passed", s.passed},
                       {"truth_passed", s.truth_passed},
                       {"aligned", s.aligned},
                       {"defect_out_min", s.defect_out_min},
                       {"defect_out_median", s.defect_out_median},
                       {"other_out_median", s.other_out_median},
                       {"other_out_max", s.other_out_max},
                       {"truth_other_out_max", s.truth_other_out_max},
                       {"coverage_median", s.coverage_median},
                       {"pose_error_mm_median", s.pose_error_mm_median}});
  Json& cases = j["per_case"] = Json::array();
  for (const InspectionCase& c : report.cases)
    cases.push_back({{"defect", ToString(c.defect)},
                     {"seed", c.seed},
                     {"description", c.description},
                     {"points", c.points},
                     {"defect_points", c.defect_points},
                     {"border_points", c.border_points},
                     {"other_points", c.other_points},
                     {"defect_out", c.defect_out},
                     {"other_out", c.other_out},
                     {"defect_median_mm", c.defect_median_mm},
                     {"truth_defect_out", c.truth_defect_out},
                     {"truth_other_out", c.truth_other_out},
                     {"verdict", c.verdict},
                     {"score", c.score},
                     {"rre_deg", c.rre_deg},
                     {"pose_error_mm", c.pose_error_mm},
                     {"coverage", c.coverage},
                     {"register_ms", c.register_ms},
                     {"inspect_ms", c.inspect_ms},
                     {"pass", c.pass},
                     {"truth_pass", c.truth_pass},
                     {"failure", c.failure},
                     {"error", c.error}});
  return j;
}

}  // namespace r3pm::bench
