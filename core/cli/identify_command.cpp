// r3pm identify: which CAD model of a folder a scan shows, ranked by the
// verification score of each candidate's registration (pipeline/identification.h).

#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/io/bundled_data.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/identification.h"
#include "register_session.h"

namespace r3pm::cli {
namespace {

struct IdentifyArgs {
  RegisterArgs registration;
  std::string candidates;  // comma-separated ids
  int shortlist = IdentificationOptions{}.shortlist;
  double budget_ms = IdentificationOptions{}.budget_ms;
};

std::vector<std::string> SplitIds(const std::string& text) {
  std::vector<std::string> ids;
  if (text.empty()) return ids;
  std::stringstream in(text);
  std::string id;
  while (std::getline(in, id, ',')) ids.push_back(id);
  if (text.back() == ',') ids.emplace_back();  // "a," names an empty id: an error, not "a"
  return ids;
}

nlohmann::json IdentificationJson(const IdentificationResult& result,
                                  const std::filesystem::path& scan,
                                  const std::string& model_version, double load_ms) {
  nlohmann::json candidates = nlohmann::json::array();
  for (const CandidateResult& c : result.candidates) {
    nlohmann::json j = {
        {"cad_id", c.cad_id}, {"stage", ToString(c.stage)}, {"shape_distance", c.shape_distance}};
    if (c.registration) {
      j["score"] = c.registration->verdict.score;
      j["verdict"] = ToString(c.registration->verdict.status);
      j["transform"] = MatrixJson(c.registration->transform);
      j["fitness"] = c.registration->quality.fitness;
    } else {
      j["score"] = nullptr;
      j["verdict"] = nullptr;
      j["transform"] = nullptr;
    }
    if (!c.failure.empty()) j["failure"] = c.failure;
    candidates.push_back(std::move(j));
  }
  return {{"scan", scan.string()},
          {"model_version", model_version},
          {"cad_id", result.cad_id ? nlohmann::json(*result.cad_id) : nlohmann::json()},
          {"candidates", candidates},
          {"times_ms",
           {{"load", load_ms},
            {"prune", result.prune_ms},
            {"register", result.register_ms},
            {"total", result.total_ms}}}};
}

void PrintText(const IdentificationResult& result) {
  std::ostringstream out;
  out << "part         " << (result.cad_id ? *result.cad_id : "unknown (no candidate aligned)")
      << "\n";
  out << std::fixed << std::setprecision(3);
  for (const CandidateResult& c : result.candidates) {
    out << "  " << std::left << std::setw(24) << c.cad_id << " " << std::setw(16)
        << ToString(c.stage);
    if (c.registration)
      out << " score " << c.registration->verdict.score << "  "
          << ToString(c.registration->verdict.status);
    if (!c.failure.empty()) out << " " << c.failure;
    out << "\n";
  }
  out << std::setprecision(1) << "times_ms     prune " << result.prune_ms << ", register "
      << result.register_ms << ", total " << result.total_ms << "\n";
  std::cout << out.str();
}

int RunIdentify(const IdentifyArgs& args, bool model_given) {
  Stopwatch load_watch;
  const PointCloud scan = ReadPointCloud(args.registration.scan);
  IdentificationOptions options;
  options.candidates = SplitIds(args.candidates);
  options.shortlist = args.shortlist;
  options.budget_ms = args.budget_ms;
  options.registration = OptionsFromArgs(args.registration);
  ValidateIdentificationOptions(options);
  std::string model_version;
  const auto net =
      LoadNetwork(args.registration, options.registration, model_given, &model_version);
  CadLibrarySettings settings;
  settings.threads = args.registration.threads;
  const std::filesystem::path dir = args.registration.cad_dir.empty()
                                        ? DefaultCadDir()
                                        : std::filesystem::path(args.registration.cad_dir);
  const CadLibrary library = CadLibrary::LoadDirectory(dir, net.get(), settings);
  for (const CadLoadProblem& problem : library.problems())
    std::cerr << "r3pm: note: " << problem.file.string() << " skipped: " << problem.reason << "\n";
  // A scan unit without a CAD unit means the library's own (its units.txt).
  if (!args.registration.scan_unit.empty() && args.registration.cad_unit.empty() &&
      library.size() > 0) {
    const CadModel& first = library.Get(library.ids().front());
    options.registration.scan_to_cad_scale =
        UnitScale(LengthUnitFromString(args.registration.scan_unit), first.unit);
  }
  const double load_ms = load_watch.ElapsedMs();
  const Registrar registrar(net);
  const IdentificationResult result = Identify(registrar, scan, library, options);
  if (args.registration.json)
    std::cout << IdentificationJson(result, args.registration.scan, model_version, load_ms).dump(2)
              << "\n";
  else
    PrintText(result);
  return 0;
}

}  // namespace

Command AddIdentifyCommand(CLI::App& app) {
  auto args = std::make_shared<IdentifyArgs>();
  CLI::App* sub = app.add_subcommand(
      "identify", "Find which CAD model of a folder a scan shows (or that none does)");
  sub->add_option("--cad-dir", args->registration.cad_dir,
                  "Folder of CAD models to choose from (default " + DefaultCadDir().string() + ")")
      ->envname("R3PM_CAD_DIR");
  sub->add_option("--scan", args->registration.scan, "Scan cloud (PLY/PCD/XYZ/CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--candidates", args->candidates,
                  "Comma-separated CAD ids to choose from (default: every model of --cad-dir)");
  sub->add_option("--shortlist", args->shortlist,
                  "Candidates registered in full after the cheap pruning")
      ->capture_default_str();
  sub->add_option("--identification-budget-ms", args->budget_ms,
                  "Time for the whole identification, ms (--budget-ms is each registration's)")
      ->capture_default_str();
  CLI::Option* model = AddRegistrationFlags(*sub, args->registration);
  return [args, model] { return RunIdentify(*args, model->count() > 0); };
}

}  // namespace r3pm::cli
