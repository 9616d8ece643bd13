// r3pm register: a scan (or a folder of scans) against one CAD model; results as
// text or JSON on stdout (one scan), or as JSON lines / CSV (a folder, batch_register.cpp).

#include <algorithm>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/io/bundled_data.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/model_loading.h"
#include "register_session.h"

namespace r3pm::cli {
namespace {

Eigen::Vector3d ParseVector3(const std::string& text, const std::string& flag) {
  Eigen::Vector3d v;
  std::stringstream in(text);
  std::string item;
  int n = 0;
  while (std::getline(in, item, ',')) {
    if (n == 3) break;
    try {
      size_t used = 0;
      v(n) = std::stod(item, &used);
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(ErrorCode::kInvalidArgument, flag + ": '" + item + "' is not a number");
    }
    ++n;
  }
  if (n != 3 || std::getline(in, item))
    throw Error(ErrorCode::kInvalidArgument,
                flag + " needs three comma-separated numbers, got '" + text + "'");
  return v;
}

void PrintText(const RegistrationResult& r, const std::string& model_version) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(6);
  out << "transform (scan -> CAD, scan units):\n";
  for (int i = 0; i < 4; ++i) {
    out << " ";
    for (int k = 0; k < 4; ++k) out << " " << std::setw(12) << r.transform(i, k);
    out << "\n";
  }
  out << "fitness      " << r.quality.fitness << "  (" << r.quality.inliers
      << " inliers within tau)\n";
  out << "inlier_rmse  ";
  if (r.quality.inlier_rmse)
    out << *r.quality.inlier_rmse << "\n";
  else
    out << "undefined (no inliers)\n";
  out << "chamfer      " << r.quality.chamfer << "\n";
  out << "verdict      " << ToString(r.verdict.status) << "  (score " << r.verdict.score
      << ", margin " << r.verdict.margin << "; found by " << ToString(r.record.winner) << ", "
      << r.record.hypotheses << " hypotheses)\n";
  out << "tolerance    " << r.quality.tau << "\n";
  out << "points       received " << r.points_received << ", non-finite dropped "
      << r.non_finite_dropped << ", used " << r.points_used << "\n";
  out << std::setprecision(2);
  out << "times_ms     preprocess " << r.times.preprocess_ms << ", coarse " << r.times.coarse_ms
      << ", hypotheses " << r.times.hypotheses_ms << ", fine " << r.times.fine_ms << ", evaluate "
      << r.times.evaluate_ms << ", total " << r.times.total_ms << "\n";
  out << "model        " << model_version << "\n";
  std::cout << out.str();
}

// --cad is a file, or the id (file stem) of a model in the CAD folder, as the server names them.
std::filesystem::path ResolveCadFile(const RegisterArgs& args) {
  const std::filesystem::path given(args.cad);
  std::error_code ec;
  if (std::filesystem::is_regular_file(given, ec)) return given;
  const std::filesystem::path dir =
      args.cad_dir.empty() ? DefaultCadDir() : std::filesystem::path(args.cad_dir);
  std::vector<std::filesystem::path> models;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec))
    if (entry.is_regular_file() && IsCadFile(entry.path())) models.push_back(entry.path());
  std::sort(models.begin(), models.end());
  for (const std::filesystem::path& model : models)
    if (model.stem() == given) return model;
  std::string ids;
  for (const std::filesystem::path& model : models)
    ids += (ids.empty() ? "" : ", ") + model.stem().string();
  throw Error(ErrorCode::kInvalidArgument,
              "--cad '" + args.cad + "' is neither a file nor a model of the CAD folder " +
                  dir.string() +
                  (ids.empty() ? " (which has no CAD files)" : " (its ids: " + ids + ")"));
}

int RunRegister(const RegisterArgs& args, bool model_given) {
  Stopwatch load_watch;
  const PointCloud scan = ReadPointCloud(args.scan);  // bad input fails before any slow loading
  RegisterSession session = OpenSession(args, model_given);
  session.load_ms = load_watch.ElapsedMs();
  const Registrar registrar(session.net);
  const RegistrationResult result = registrar.Register(scan, *session.cad, session.options);
  if (!args.out.empty()) {
    PointCloud aligned;
    aligned.points = TransformPoints(result.transform, scan.points);
    WritePly(args.out, aligned);
  }
  if (args.json)
    std::cout << ResultJson(args, session, args.scan, result).dump(2) << "\n";
  else
    PrintText(result, session.model_version);
  return 0;
}

}  // namespace

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

RegistrationOptions OptionsFromArgs(const RegisterArgs& args) {
  RegistrationOptions options;
  options.coarse = CoarseMethodFromString(args.coarse);
  options.fine.method = FineMethodFromString(args.refine);
  options.iterations = args.iterations;
  options.points = args.points;
  options.fine_points = args.fine_points;
  options.seed = args.seed;
  options.hypotheses = args.hypotheses.Resolve();
  if (!args.sensor.empty()) options.sensor_position = ParseVector3(args.sensor, "--sensor");
  options.threads = args.threads;
  if (args.tolerance > 0)
    options.tolerance = args.tolerance;
  else if (args.tolerance < 0)
    throw Error(ErrorCode::kInvalidArgument, "--tolerance must be positive");
  if (!args.scan_unit.empty() || !args.cad_unit.empty()) {
    const LengthUnit scan_unit =
        LengthUnitFromString(args.scan_unit.empty() ? args.cad_unit : args.scan_unit);
    const LengthUnit cad_unit =
        LengthUnitFromString(args.cad_unit.empty() ? args.scan_unit : args.cad_unit);
    options.scan_to_cad_scale = UnitScale(scan_unit, cad_unit);
  }
  if (!args.initial_guess.empty()) options.initial_guess = ReadTransform(args.initial_guess);
  ValidateOptions(options);
  return options;
}

std::shared_ptr<const R3pmNet> LoadNetwork(const RegisterArgs& args,
                                           const RegistrationOptions& options, bool model_given,
                                           std::string* model_version) {
  *model_version = "none";
  if (options.coarse != CoarseMethod::kR3pm) return nullptr;
  LoadedModel loaded = LoadModelOrDefault(args.model, !model_given);
  if (loaded.is_default_initialisation)
    std::cerr << "r3pm: note: no model at " << args.model
              << "; using the untrained seeded network\n";
  *model_version = loaded.net->weights().model_version;
  return loaded.net;
}

RegisterSession OpenSession(const RegisterArgs& args, bool model_given) {
  Stopwatch watch;
  RegisterSession session;
  session.options = OptionsFromArgs(args);
  const RegistrationOptions& options = session.options;
  session.cad_file = ResolveCadFile(args);

  session.net = LoadNetwork(args, options, model_given, &session.model_version);
  CadLibrarySettings settings;
  settings.threads = args.threads;
  const std::string id = session.cad_file.stem().string();
  session.cad =
      HasFaces(session.cad_file)
          ? CadLibrary::BuildModel(id, ReadMesh(session.cad_file), session.net.get(), settings)
          : CadLibrary::BuildModel(id, ReadPointCloud(session.cad_file), 0, session.net.get(),
                                   settings);
  session.load_ms = watch.ElapsedMs();
  return session;
}

nlohmann::json ResultJson(const RegisterArgs& args, const RegisterSession& session,
                          const std::filesystem::path& scan, const RegistrationResult& r) {
  nlohmann::json j;
  j["cad"] = session.cad_file.string();
  j["scan"] = scan.string();
  j["model_version"] = session.model_version;
  j["transform"] = MatrixJson(r.transform);
  j["fitness"] = r.quality.fitness;
  j["inlier_rmse_defined"] = r.quality.inlier_rmse.has_value();
  j["inlier_rmse"] =
      r.quality.inlier_rmse ? nlohmann::json(*r.quality.inlier_rmse) : nlohmann::json();
  j["chamfer"] = r.quality.chamfer;
  j["tolerance"] = r.quality.tau;
  j["inliers"] = r.quality.inliers;
  j["points_received"] = r.points_received;
  j["non_finite_dropped"] = r.non_finite_dropped;
  j["points_used"] = r.points_used;
  j["coarse"] = {{"method", args.coarse}, {"iterations", r.coarse.iterations.size()}};
  j["refine"] = {
      {"method", args.refine}, {"converged", r.fine.converged}, {"iterations", r.fine.iterations}};
  j["verdict"] = {
      {"status", ToString(r.verdict.status)},
      {"score", r.verdict.score},
      {"margin", r.verdict.margin},
      {"scan_share", r.verification.scan_share},
      {"seen_share",
       r.verification.visibility ? nlohmann::json(r.verification.seen_share) : nlohmann::json()},
      {"seen_through",
       r.verification.visibility ? nlohmann::json(r.verification.seen_through) : nlohmann::json()}};
  j["runner_up"] = r.runner_up ? nlohmann::json{{"transform", MatrixJson(r.runner_up->transform)},
                                                {"score", r.runner_up->verification.score},
                                                {"source", ToString(r.runner_up->source)}}
                               : nlohmann::json();
  nlohmann::json sources = nlohmann::json::array();
  for (const SourceRecord& source : r.record.sources)
    sources.push_back({{"source", ToString(source.source)},
                       {"hypotheses", source.hypotheses},
                       {"ms", source.ms}});
  j["hypotheses"] = {{"winner", ToString(r.record.winner)},
                     {"tried", r.record.hypotheses},
                     {"budget_spent", r.record.budget_spent},
                     {"verification_tolerance", r.record.verification_tolerance},
                     {"scan_noise", r.record.scan_noise},
                     {"sources", sources}};
  j["times_ms"] = {{"load", session.load_ms},     {"preprocess", r.times.preprocess_ms},
                   {"coarse", r.times.coarse_ms}, {"hypotheses", r.times.hypotheses_ms},
                   {"fine", r.times.fine_ms},     {"evaluate", r.times.evaluate_ms},
                   {"total", r.times.total_ms}};
  return j;
}

CLI::Option* AddRegistrationFlags(CLI::App& command_ref, RegisterArgs& args_ref) {
  RegisterArgs* args = &args_ref;
  CLI::App* command = &command_ref;
  args->model = DefaultModelPath().string();
  CLI::Option* model = command->add_option("--model", args->model, "Weights file (.r3w)")
                           ->envname("R3PM_MODEL")
                           ->capture_default_str();
  command->add_option("--coarse", args->coarse, "Coarse method: r3pm | none")
      ->capture_default_str();
  command->add_option("--refine", args->refine, "Fine method: gicp | icp | none")
      ->capture_default_str();
  command->add_option("--iterations", args->iterations, "Coarse iterations K")
      ->capture_default_str();
  command->add_option("--points", args->points, "Scan points N entering the network")
      ->capture_default_str();
  command->add_option("--fine-points", args->fine_points, "Scan points entering GICP/ICP")
      ->capture_default_str();
  command->add_option(
      "--tolerance", args->tolerance,
      "Inlier distance tau in scan units (default: 1% of the CAD bounding-box diagonal)");
  args->hypotheses.Add(*command);
  command->add_option(
      "--sensor", args->sensor,
      "Sensor position x,y,z in the scan's frame and units (default: the frame's origin)");
  command->add_option("--seed", args->seed, "Subsampling seed")->capture_default_str();
  command->add_option("--threads", args->threads, "Threads for this registration")
      ->capture_default_str();
  command->add_option("--scan-unit", args->scan_unit,
                      "Unit of the scan: mm | cm | m | inch (default: the CAD's)");
  command->add_option("--cad-unit", args->cad_unit,
                      "Unit of the CAD file: mm | cm | m | inch (default: the scan's)");
  command->add_option(
      "--initial-guess", args->initial_guess,
      "Initial scan -> CAD pose (4x4 text file, scan units), e.g. the fixture's nominal pose");
  command->add_flag("--json", args->json,
                    "Print one JSON object (fields documented in the README)");
  return model;
}

Command AddRegisterCommand(CLI::App& app) {
  auto args = std::make_shared<RegisterArgs>();
  CLI::App* sub =
      app.add_subcommand("register", "Register a scan to a CAD model and print the transform");
  sub->add_option(
         "--cad", args->cad,
         "CAD model: a mesh (STL/OBJ/OFF/PLY) or cloud file, or the id of one in --cad-dir")
      ->required();
  sub->add_option(
         "--cad-dir", args->cad_dir,
         "Folder of CAD models that --cad ids name (default " + DefaultCadDir().string() + ")")
      ->envname("R3PM_CAD_DIR");
  auto* scan = sub->add_option("--scan", args->scan, "Scan cloud (PLY/PCD/XYZ/CSV)")
                   ->check(CLI::ExistingFile);
  auto* scan_dir =
      sub->add_option("--scan-dir", args->scan_dir,
                      "Register every scan file of this folder (batch): one result per scan in "
                      "--out (.jsonl or .csv; default JSON lines on stdout), a summary at the end")
          ->check(CLI::ExistingDirectory);
  scan->excludes(scan_dir);
  CLI::Option* model = AddRegistrationFlags(*sub, *args);
  sub->add_option(
      "--out", args->out,
      "One scan: write it aligned, as PLY. --scan-dir: the results file, .jsonl or .csv");
  return [args, model, scan, scan_dir] {
    if (scan->count() == 0 && scan_dir->count() == 0)
      throw Error(ErrorCode::kInvalidArgument,
                  "give the scan: --scan FILE, or --scan-dir DIR for a batch");
    const bool model_given = model->count() > 0;
    if (scan_dir->count() > 0) return RunBatch(*args, OpenSession(*args, model_given));
    return RunRegister(*args, model_given);
  };
}

}  // namespace r3pm::cli
