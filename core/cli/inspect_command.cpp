// r3pm inspect: register a scan, then measure it against the CAD surface:
// deviation statistics, tolerance bands, coverage (inspection/inspection.h);
// optionally every point's deviation as a coloured PLY and a report picture.

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/inspection/colour_map.h"
#include "r3pm/io/cloud_io.h"
#include "register_session.h"
#include "report/inspection_picture.h"

namespace r3pm::cli {
namespace {

struct InspectArgs {
  RegisterArgs registration;
  std::string bands;  // comma-separated half-widths, scan unit
  double tolerance = 0, max_deviation = 0;
  std::string deviations;  // PLY of the aligned scan with a deviation property
  std::string report;      // .png or .html
};

std::vector<double> ParseBands(const std::string& text) {
  std::vector<double> bands;
  if (text.empty()) return bands;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      bands.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(ErrorCode::kInvalidArgument, "--bands: '" + item + "' is not a number");
    }
  }
  return bands;
}

std::string ReportKind(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension != ".png" && extension != ".html" && extension != ".htm")
    throw Error(ErrorCode::kInvalidArgument,
                "--report " + path + ": the picture is written as .png or .html");
  return extension == ".png" ? "png" : "html";
}

nlohmann::json InspectionJson(const InspectionReport& r) {
  nlohmann::json bands = nlohmann::json::array();
  for (const BandShare& b : r.bands)
    bands.push_back({{"limit", b.limit}, {"points", b.points}, {"share", b.share}});
  const DeviationStatistics& d = r.deviation;
  return {{"reference", ToString(r.reference)},
          {"inspected_points", r.inspected},
          {"unrelated_points", r.unrelated},
          {"max_deviation", r.max_deviation},
          {"deviation",
           {{"mean", d.mean},
            {"std", d.std},
            {"min", d.min},
            {"max", d.max},
            {"p50", d.p50},
            {"p90", d.p90},
            {"p95", d.p95},
            {"p99", d.p99}}},
          {"bands", bands},
          {"tolerance", r.tolerance},
          {"out_of_tolerance_points", r.out_of_tolerance},
          {"coverage", r.coverage},
          {"coverage_radius", r.coverage_radius}};
}

void PrintText(const RegistrationResult& result) {
  const InspectionReport& r = *result.inspection;
  std::ostringstream out;
  out << std::setprecision(4);
  out << "verdict      " << ToString(result.verdict.status) << " (score " << result.verdict.score
      << "), fitness " << result.quality.fitness << "\n";
  if (result.surface_fit) {
    const SurfaceFitResult& fit = *result.surface_fit;
    out << "surface fit  " << ToString(fit.status) << ", " << fit.iterations << " iterations: RMS "
        << fit.rms << " of the " << fit.inliers << " points within ±" << fit.floor_trim
        << " (at the registration's pose " << fit.start_rms << " of " << fit.start_inliers << ")\n";
  }
  out << "deviation    mean " << r.deviation.mean << ", std " << r.deviation.std << ", min "
      << r.deviation.min << ", max " << r.deviation.max << "  (distances to the CAD "
      << ToString(r.reference) << (r.reference == SurfaceKind::kMesh ? ", signed" : ", unsigned")
      << ")\n";
  out << "percentiles  p50 " << r.deviation.p50 << ", p90 " << r.deviation.p90 << ", p95 "
      << r.deviation.p95 << ", p99 " << r.deviation.p99 << "\n";
  for (const BandShare& b : r.bands)
    out << "within ±" << std::left << std::setw(8) << b.limit << std::right << " "
        << std::setprecision(2) << std::fixed << 100.0 * b.share << " %" << std::defaultfloat
        << std::setprecision(4) << "\n";
  out << "out of ±" << r.tolerance << "  " << r.out_of_tolerance << " of " << r.inspected
      << " points (" << r.unrelated << " farther than " << r.max_deviation << " left out)\n";
  out << "coverage     " << std::fixed << std::setprecision(1) << 100.0 * r.coverage
      << " % of the CAD surface\n";
  std::cout << out.str();
}

// The report is drawn in the scan's unit, like every figure of the result.
report::InspectionPicture Picture(const InspectArgs& args, const RegisterSession& session,
                                  const PointCloud& scan, const RegistrationResult& result,
                                  const TriangleMesh* mesh, const Points* cad_points) {
  report::InspectionPicture picture;
  picture.mesh = mesh;
  picture.cad_points = cad_points;
  picture.scan = TransformPoints(result.transform, scan.points);
  picture.deviations = result.inspection->deviations;
  const InspectionReport& r = *result.inspection;
  picture.colour_limit = r.bands.empty() ? 3 * r.tolerance : r.bands.back().limit;
  picture.tolerance = r.tolerance;
  picture.unit = args.registration.scan_unit.empty() ? std::string(ToString(session.cad->unit))
                                                     : args.registration.scan_unit;
  picture.title =
      session.cad->id + " — " + std::filesystem::path(args.registration.scan).filename().string();
  picture.report = r;
  return picture;
}

int RunInspect(const InspectArgs& args, bool model_given) {
  Stopwatch load_watch;
  const PointCloud scan = ReadPointCloud(args.registration.scan);
  const std::string report_kind = args.report.empty() ? "" : ReportKind(args.report);
  RegisterSession session = OpenSession(args.registration, model_given);
  InspectionSettings settings;
  settings.bands = ParseBands(args.bands);
  if (args.tolerance > 0) settings.tolerance = args.tolerance;
  if (args.max_deviation > 0) settings.max_deviation = args.max_deviation;
  if (args.tolerance < 0 || args.max_deviation < 0)
    throw Error(ErrorCode::kInvalidArgument,
                "--inspection-tolerance and --max-deviation must be positive");
  settings.per_point = !args.deviations.empty() || !args.report.empty();
  ValidateInspectionSettings(settings);
  session.options.inspection = settings;
  session.load_ms = load_watch.ElapsedMs();
  const Registrar registrar(session.net);
  const RegistrationResult result = registrar.Register(scan, *session.cad, session.options);
  const InspectionReport& report = *result.inspection;

  if (!args.deviations.empty()) {
    PlyPointExtras extras;
    extras.scalar_name = "deviation";
    extras.scalar = report.deviations;
    const double limit = report.bands.empty() ? 3 * report.tolerance : report.bands.back().limit;
    extras.colours.reserve(report.deviations.size());
    for (float d : report.deviations) {
      const Rgb c = DeviationColour(d, limit);
      extras.colours.push_back({c.r, c.g, c.b});
    }
    WritePly(args.deviations, TransformPoints(result.transform, scan.points), extras);
  }
  if (!args.report.empty()) {
    // The CAD model in the scan's unit, like the aligned scan.
    const double to_scan = 1.0 / session.options.scan_to_cad_scale;
    TriangleMesh mesh;
    Points cad_points;
    if (session.cad->surface && session.cad->surface->kind() == SurfaceKind::kMesh) {
      mesh = session.cad->surface->mesh();
      mesh.vertices *= static_cast<float>(to_scan);
    } else {
      cad_points = session.cad->evaluation_points * static_cast<float>(to_scan);
    }
    const report::InspectionPicture picture =
        Picture(args, session, scan, result, mesh.empty() ? nullptr : &mesh,
                mesh.empty() ? &cad_points : nullptr);
    if (report_kind == "png")
      report::WriteInspectionPng(args.report, picture);
    else
      report::WriteInspectionHtml(args.report, picture);
  }
  if (args.registration.json) {
    nlohmann::json j = ResultJson(args.registration, session, args.registration.scan, result);
    j["inspection"] = InspectionJson(report);
    if (result.surface_fit) {
      const SurfaceFitResult& fit = *result.surface_fit;
      j["surface_fit"] = {{"status", ToString(fit.status)},
                          {"iterations", fit.iterations},
                          {"points", fit.points},
                          {"floor_trim", fit.floor_trim},
                          {"inliers", fit.inliers},
                          {"rms", fit.rms},
                          {"start_inliers", fit.start_inliers},
                          {"start_rms", fit.start_rms}};
    }
    j["times_ms"]["inspect"] = result.times.inspect_ms;
    std::cout << j.dump(2) << "\n";
  } else {
    PrintText(result);
  }
  return 0;
}

}  // namespace

Command AddInspectCommand(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* sub = app.add_subcommand(
      "inspect", "Register a scan, then report its deviation from the CAD surface and coverage");
  sub->add_option(
         "--cad", args->registration.cad,
         "CAD model: a mesh (STL/OBJ/OFF/PLY) or cloud file, or the id of one in --cad-dir")
      ->required();
  sub->add_option("--cad-dir", args->registration.cad_dir,
                  "Folder of CAD models that --cad ids name")
      ->envname("R3PM_CAD_DIR");
  sub->add_option("--scan", args->registration.scan, "Scan cloud (PLY/PCD/XYZ/CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--bands", args->bands,
                  "Tolerance bands: increasing half-widths in scan units, comma-separated "
                  "(default 0.1,0.3,1.0 mm)");
  sub->add_option("--inspection-tolerance", args->tolerance,
                  "Points with |deviation| above this are out of tolerance (default 0.3 mm)");
  sub->add_option("--max-deviation", args->max_deviation,
                  "Points farther than this from the CAD surface are not part of the part "
                  "(default: 3 x the largest band, at least the registration tolerance)");
  sub->add_option("--deviations", args->deviations,
                  "Write the aligned scan as PLY with a 'deviation' property and colours");
  sub->add_option("--report", args->report,
                  "Write the inspection picture: report.png, or report.html (the picture and "
                  "the figures in one file)");
  CLI::Option* model = AddRegistrationFlags(*sub, args->registration);
  return [args, model] { return RunInspect(*args, model->count() > 0); };
}

}  // namespace r3pm::cli
