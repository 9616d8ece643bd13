// r3pm register: one scan against one CAD file, result on stdout as text or JSON.

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/pipeline/model_loading.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm::cli {
namespace {

struct RegisterArgs {
  std::string cad, scan, model = R3PM_DEFAULT_MODEL, out, initial_guess;
  std::string coarse = "r3pm", refine = "gicp";
  std::string scan_unit, cad_unit;
  int iterations = 5, threads = 1;
  long points = 512, fine_points = 1024;
  double tolerance = 0;
  double fine_retry_below = RegistrationOptions{}.fine_retry_below_fitness;
  double fine_retry_turn = RegistrationOptions{}.fine_retry_turn_deg;
  int fine_retry_shifts = RegistrationOptions{}.fine_retry_shift_steps;
  int fine_retry_probe_iterations = RegistrationOptions{}.fine_retry_probe_iterations;
  int fine_retry_voted = RegistrationOptions{}.fine_retry_voted_starts;
  int fine_retry_global = RegistrationOptions{}.fine_retry_global_starts;
  int fine_retry_orientations = RegistrationOptions{}.fine_retry_orientation_starts;
  uint64_t seed = 0;
  bool json = false;
};

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

// The documented, stable JSON of `r3pm register --json` (README, "Result JSON").
nlohmann::json ResultJson(const RegisterArgs& args, const RegistrationResult& r,
                          const std::string& model_version, double load_ms) {
  nlohmann::json j;
  j["cad"] = args.cad;
  j["scan"] = args.scan;
  j["model_version"] = model_version;
  j["transform"] = MatrixJson(r.transform);
  j["fitness"] = r.quality.fitness;
  j["inlier_rmse_defined"] = r.quality.inlier_rmse.has_value();
  j["inlier_rmse"] = r.quality.inlier_rmse ? nlohmann::json(*r.quality.inlier_rmse) : nlohmann::json();
  j["chamfer"] = r.quality.chamfer;
  j["tolerance"] = r.quality.tau;
  j["inliers"] = r.quality.inliers;
  j["points_received"] = r.points_received;
  j["non_finite_dropped"] = r.non_finite_dropped;
  j["points_used"] = r.points_used;
  j["coarse"] = {{"method", args.coarse}, {"iterations", r.coarse.iterations.size()}};
  j["refine"] = {{"method", args.refine},
                {"converged", r.fine.converged},
                {"iterations", r.fine.iterations},
                {"attempts", r.fine_attempts}};
  j["times_ms"] = {{"load", load_ms},
                   {"preprocess", r.times.preprocess_ms},
                   {"coarse", r.times.coarse_ms},
                   {"fine", r.times.fine_ms},
                   {"evaluate", r.times.evaluate_ms},
                   {"total", r.times.total_ms}};
  return j;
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
  out << "fitness      " << r.quality.fitness << "  (" << r.quality.inliers << " inliers within tau)\n";
  out << "inlier_rmse  ";
  if (r.quality.inlier_rmse) out << *r.quality.inlier_rmse << "\n";
  else out << "undefined (no inliers)\n";
  out << "chamfer      " << r.quality.chamfer << "\n";
  out << "tolerance    " << r.quality.tau << "\n";
  out << "points       received " << r.points_received << ", non-finite dropped " << r.non_finite_dropped
      << ", used " << r.points_used << "\n";
  out << std::setprecision(2);
  out << "times_ms     preprocess " << r.times.preprocess_ms << ", coarse " << r.times.coarse_ms
      << ", fine " << r.times.fine_ms << ", evaluate " << r.times.evaluate_ms << ", total "
      << r.times.total_ms << "\n";
  out << "model        " << model_version << "\n";
  std::cout << out.str();
}

int RunRegister(const RegisterArgs& args, bool model_given) {
  Stopwatch load_watch;
  RegistrationOptions options;
  options.coarse = CoarseMethodFromString(args.coarse);
  options.fine.method = FineMethodFromString(args.refine);
  options.iterations = args.iterations;
  options.points = args.points;
  options.fine_points = args.fine_points;
  options.seed = args.seed;
  options.fine_retry_below_fitness = args.fine_retry_below;
  options.fine_retry_turn_deg = args.fine_retry_turn;
  options.fine_retry_shift_steps = args.fine_retry_shifts;
  options.fine_retry_probe_iterations = args.fine_retry_probe_iterations;
  options.fine_retry_voted_starts = args.fine_retry_voted;
  options.fine_retry_global_starts = args.fine_retry_global;
  options.fine_retry_orientation_starts = args.fine_retry_orientations;
  options.threads = args.threads;
  if (args.tolerance > 0) options.tolerance = args.tolerance;
  else if (args.tolerance < 0) throw Error(ErrorCode::kInvalidArgument, "--tolerance must be positive");
  if (!args.scan_unit.empty() || !args.cad_unit.empty()) {
    const LengthUnit scan_unit = LengthUnitFromString(args.scan_unit.empty() ? args.cad_unit : args.scan_unit);
    const LengthUnit cad_unit = LengthUnitFromString(args.cad_unit.empty() ? args.scan_unit : args.cad_unit);
    options.scan_to_cad_scale = UnitScale(scan_unit, cad_unit);
  }
  if (!args.initial_guess.empty()) options.initial_guess = ReadTransform(args.initial_guess);
  ValidateOptions(options);

  const PointCloud scan = ReadPointCloud(args.scan);  // bad input fails before any slow loading
  std::shared_ptr<const R3pmNet> net;
  std::string model_version = "none";
  if (options.coarse == CoarseMethod::kR3pm) {
    LoadedModel loaded = LoadModelOrDefault(args.model, !model_given);
    if (loaded.is_default_initialisation)
      std::cerr << "r3pm: note: no model at " << args.model << "; using the untrained seeded network\n";
    net = loaded.net;
    model_version = net->weights().model_version;
  }
  CadLibrarySettings settings;
  settings.threads = args.threads;
  const std::string id = std::filesystem::path(args.cad).stem().string();
  std::shared_ptr<const CadModel> cad =
      HasFaces(args.cad) ? CadLibrary::BuildModel(id, ReadMesh(args.cad), net.get(), settings)
                         : CadLibrary::BuildModel(id, ReadPointCloud(args.cad), 0, net.get(), settings);
  const double load_ms = load_watch.ElapsedMs();

  const Registrar registrar(net);
  const RegistrationResult result = registrar.Register(scan, *cad, options);
  if (!args.out.empty()) {
    PointCloud aligned;
    aligned.points = TransformPoints(result.transform, scan.points);
    WritePly(args.out, aligned);
  }
  if (args.json) std::cout << ResultJson(args, result, model_version, load_ms).dump(2) << "\n";
  else PrintText(result, model_version);
  return 0;
}

}  // namespace

Command AddRegisterCommand(CLI::App& app) {
  auto args = std::make_shared<RegisterArgs>();
  CLI::App* sub = app.add_subcommand("register", "Register a scan to a CAD model and print the transform");
  sub->add_option("--cad", args->cad, "CAD model: mesh (STL/OBJ/OFF/PLY) or cloud")->required()->check(CLI::ExistingFile);
  sub->add_option("--scan", args->scan, "Scan cloud (PLY/PCD/XYZ/CSV)")->required()->check(CLI::ExistingFile);
  auto* model = sub->add_option("--model", args->model, "Weights file (.r3w)")->capture_default_str();
  sub->add_option("--coarse", args->coarse, "Coarse method: r3pm | none")->capture_default_str();
  sub->add_option("--refine", args->refine, "Fine method: gicp | icp | none")->capture_default_str();
  sub->add_option("--iterations", args->iterations, "Coarse iterations K")->capture_default_str();
  sub->add_option("--points", args->points, "Scan points N entering the network")->capture_default_str();
  sub->add_option("--fine-points", args->fine_points, "Scan points entering GICP/ICP")->capture_default_str();
  sub->add_option("--tolerance", args->tolerance,
                  "Inlier distance tau in scan units (default: 1% of the CAD bounding-box diagonal)");
  sub->add_option("--fine-retry-below", args->fine_retry_below,
                  "Retry GICP from shifted starts when its fitness is below this (0: never)")
      ->capture_default_str();
  sub->add_option("--fine-retry-turn", args->fine_retry_turn,
                  "Degrees the retry also turns its starts about the CAD's principal axes (0: shifts only)")
      ->capture_default_str();
  sub->add_option("--fine-retry-shifts", args->fine_retry_shifts,
                  "Steps (of the correspondence distance) the retry shifts its starts out to, last (1-10)")
      ->capture_default_str();
  sub->add_option("--fine-retry-probe-iterations", args->fine_retry_probe_iterations,
                  "GICP iterations of each retry probe (more: slower, converges from further)")
      ->capture_default_str();
  sub->add_option("--fine-retry-voted", args->fine_retry_voted,
                  "Starts at the translations voted for at the best fit's rotation (0-16; 0: none)")
      ->capture_default_str();
  sub->add_option("--fine-retry-global", args->fine_retry_global,
                  "Global starts from the network's local descriptors, after every local start (0-16; 0: none)")
      ->capture_default_str();
  sub->add_option("--fine-retry-orientations", args->fine_retry_orientations,
                  "Starts that lay the scan's plane faces onto the CAD's, the retry's last resort (0-16; 0: none)")
      ->capture_default_str();
  sub->add_option("--seed", args->seed, "Subsampling seed")->capture_default_str();
  sub->add_option("--threads", args->threads, "Threads for this registration")->capture_default_str();
  sub->add_option("--scan-unit", args->scan_unit, "Unit of the scan: mm | cm | m | inch (default: the CAD's)");
  sub->add_option("--cad-unit", args->cad_unit, "Unit of the CAD file: mm | cm | m | inch (default: the scan's)");
  sub->add_option("--initial-guess", args->initial_guess,
                  "Initial scan -> CAD pose (4x4 text file, scan units), e.g. the fixture's nominal pose");
  sub->add_flag("--json", args->json, "Print one JSON object (fields documented in the README)");
  sub->add_option("--out", args->out, "Write the aligned scan as PLY");
  return [args, model] { return RunRegister(*args, model->count() > 0); };
}

}  // namespace r3pm::cli
