// r3pm-bench: accuracy and speed of R3PM against the classical baselines, all on
// the same pairs in one process (ARCHITECTURE §6).
//   r3pm-bench --protocol p1|p1-partial|p2|p3 --data DIR|MANIFEST|generated[:FIRST[:COUNT]]
//              [--limit N] [--seeds S] [--methods LIST] [--threads T] [--json FILE] [--markdown
//              FILE] [--export-pairs DIR]
//   r3pm-bench --protocol identification --data models/cad [--library-sizes 10,30,100]
//              [--queries N] [--unknown-queries M] [--shortlist K] [--identify-budget-ms B]
//              [--identify-accept-score A] [--library-first-seed S] [--unknown-first-seed S]
//              [--threads T] [--json FILE] [--markdown FILE]
//   r3pm-bench --protocol inspection --data generated:FIRST:COUNT [--defects LIST] [--noise-mm S]
//              [--views V] [--inspection-tolerance T] [--rotation DEG] [--json FILE] [--markdown
//              FILE]
// Exit 0 after a complete run, 2 on bad arguments or unreadable data.

#include <CLI/CLI.hpp>
#include <chrono>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "bench/identification.h"
#include "bench/inspection_check.h"
#include "bench/methods.h"
#include "bench/p3_manifest.h"
#include "bench/report.h"
#include "hypothesis_flags.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/io/bundled_data.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/model_loading.h"

namespace {

using namespace r3pm;
using namespace r3pm::bench;

std::set<std::string> SplitList(const std::string& text) {
  std::set<std::string> out;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');)
    if (!item.empty()) out.insert(item);
  return out;
}

// "generated", "generated:FIRST" or "generated:FIRST:COUNT": procedural parts by seed.
bool ParseGenerated(const std::string& data, uint64_t* first, int* count) {
  if (data.rfind("generated", 0) != 0) return false;
  *first = 2'000'000;  // the trainer never draws from here (held-out seeds)
  *count = 100;
  std::stringstream s(data.substr(std::string("generated").size()));
  char colon;
  if (s >> colon && colon == ':') {
    s >> *first;
    if (s >> colon && colon == ':') s >> *count;
  }
  if (!s.eof() && s.fail()) throw Error(ErrorCode::kInvalidArgument, "bad --data '" + data + "'");
  if (*count < 1)
    throw Error(ErrorCode::kInvalidArgument, "--data " + data + ": count must be >= 1");
  return true;
}

std::vector<BenchPair> BuildPairs(const std::string& protocol, const std::string& data,
                                  const std::string& classes, const std::vector<uint64_t>& seeds,
                                  int limit, double rotation, int threads, bool part_symmetries) {
  if (protocol == "p3") {
    P3Settings p3;
    p3.max_rotation_deg = rotation;
    return MakeP3Pairs(ReadManifest(data), p3, seeds, limit);
  }
  ProtocolRequest request;
  request.settings = ProtocolSettings(PairProtocolFromString(protocol), rotation);
  request.seeds = seeds;
  request.limit = limit;
  request.part_symmetries = part_symmetries;
  request.threads = threads;
  ShapePoolSettings pool_settings;
  pool_settings.threads = threads;
  ShapePool pool(pool_settings);
  uint64_t first = 0;
  int count = 0;
  if (ParseGenerated(data, &first, &count)) {
    pool.AddGeneratedParts(first, limit > 0 ? std::min(count, limit) : count);
  } else {
    if (!std::filesystem::is_directory(data))
      throw Error(ErrorCode::kNotFound,
                  "--data " + data +
                      " is not a directory (development data such as "
                      "../shared/data/modelnet40_train is not shipped with R3PM)");
    pool.AddDirectory(data, {}, SplitList(classes), limit);
  }
  if (pool.empty()) throw Error(ErrorCode::kInvalidArgument, "no shapes found in " + data);
  return MakeProtocolPairs(pool, request);
}

void DumpPair(const std::filesystem::path& dir, const BenchPair& pair,
              const Eigen::Matrix4d& estimate) {
  std::filesystem::create_directories(dir);
  auto write = [&](const char* name, const Points& p) {
    PointCloud c;
    c.points = p;
    WritePly(dir / name, c);
  };
  write("source.ply", pair.source);
  write("target.ply", pair.target);
  write("aligned.ply", TransformPoints(estimate, pair.source));
}

std::vector<double> RowMajor(const Eigen::Matrix4d& m) {
  std::vector<double> out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out.push_back(m(r, c));
  return out;
}

// Every pair as PLY and every method's estimate, for a reference run of the same
// pairs elsewhere (bench/calibration/open3d_reference.py).
class PairExport {
 public:
  explicit PairExport(std::filesystem::path dir) : dir_(std::move(dir)) {}
  void Add(size_t index, const BenchPair& pair, uint64_t seed) {
    std::ostringstream name;
    name << "pair-" << std::setw(4) << std::setfill('0') << index;
    const std::filesystem::path dir = dir_ / name.str();
    std::filesystem::create_directories(dir);
    for (const auto& [file, points] :
         {std::pair{"source.ply", &pair.source}, std::pair{"target.ply", &pair.target}}) {
      PointCloud c;
      c.points = *points;
      WritePly(dir / file, c);
    }
    nlohmann::ordered_json ground_truth = nlohmann::ordered_json::array();
    for (const auto& t : pair.ground_truth) ground_truth.push_back(RowMajor(t));
    pairs_.push_back({{"dir", name.str()},
                      {"name", pair.name},
                      {"seed", seed},
                      {"open3d_seed", Open3dSeed(seed)},
                      {"ground_truth", ground_truth},
                      {"estimates", nlohmann::ordered_json::object()}});
  }
  void Estimate(Method method, const MethodRun& run) {
    pairs_.back()["estimates"][ToString(method)] = RowMajor(run.transform);
  }
  void Write(const std::string& command) const {
    std::ofstream out(dir_ / "pairs.json");
    out << nlohmann::ordered_json{{"command", command}, {"pairs", pairs_}}.dump(1) << "\n";
    if (!out) throw Error(ErrorCode::kInternal, "cannot write " + (dir_ / "pairs.json").string());
  }

 private:
  std::filesystem::path dir_;
  nlohmann::ordered_json pairs_ = nlohmann::ordered_json::array();
};

std::string CommandLine(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

}  // namespace

// The report as Markdown (always on stdout) and, where asked, as JSON and Markdown files.
void WriteReport(const std::string& markdown, const nlohmann::ordered_json& json,
                 const std::string& json_path, const std::string& md_path) {
  std::cout << markdown;
  const auto write = [](const std::string& path, const std::string& text) {
    if (path.empty()) return;
    std::ofstream out(path);
    out << text;
    if (!out) throw Error(ErrorCode::kInternal, "cannot write " + path);
  };
  write(json_path, json.dump(1) + "\n");
  write(md_path, markdown);
}

int main(int argc, char** argv) {
  CLI::App app{"r3pm-bench: R3PM against the baselines on the protocols of ARCHITECTURE §6"};
  std::string protocol, data, classes,
      methods_text =
          "r3pm,r3pm+gicp,icp,gicp,fpfh+gicp,"
          "open3d-ransac+icp@0.05,open3d-ransac+icp@0.025,"
          "open3d-fgr+icp@0.05,open3d-fgr+icp@0.025",
      json_path, md_path;
  const std::string default_model = DefaultModelPath().string();
  std::string model = default_model, dump_dir;
  int limit = -1, seeds = 1, threads = 1, iterations = 5;
  Eigen::Index points = 512;
  double rotation = 45.0;
  app.add_option(
         "--protocol", protocol,
         "p1 | p1-partial | p2 | p3 | p4 (a simulated depth-camera frame at any pose; --rotation "
         "does not apply) | identification (which part: depth-camera frames against libraries "
         "of the bundled parts in --data plus procedural ones) | inspection (parts with known "
         "defects, --data generated:FIRST:COUNT, scanned, registered and inspected)")
      ->required()
      ->check(
          CLI::IsMember({"p1", "p1-partial", "p2", "p3", "p4", "identification", "inspection"}));
  app.add_option("--data", data,
                 "Mesh / point-file directory (p1, p1-partial, p2, p4), a P3 manifest, or "
                 "generated[:FIRST[:COUNT]]")
      ->required();
  app.add_option("--classes", classes,
                 "Only these sub-directories (classes) of --data, comma-separated");
  app.add_option("--limit", limit, "Shapes (P3: manifest entries) per seed; -1 = all")
      ->capture_default_str();
  app.add_option("--seeds", seeds, "Seeds 1..S: one pass over the shapes each")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--methods", methods_text,
                 "Comma-separated methods; also open3d-ransac+icp@V and open3d-fgr+icp@V for V "
                 "0.05, 0.025")
      ->capture_default_str();
  app.add_option("--threads", threads, "Thread budget of each registration")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--rotation", rotation,
                 "Largest Euler angle of the initial misalignment (45, 90, 180)")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  app.add_option("--model", model, "R3PM-Net weights")
      ->envname("R3PM_MODEL")
      ->capture_default_str();
  app.add_option("--points", points, "Network points N of r3pm")->capture_default_str();
  app.add_option("--iterations", iterations, "Coarse iterations K of r3pm")->capture_default_str();
  int fpfh_iterations = MethodSettings{}.fpfh.max_iterations;
  app.add_option("--fpfh-iterations", fpfh_iterations, "RANSAC hypotheses of fpfh+gicp")
      ->check(CLI::Range(1, 10'000'000))
      ->capture_default_str();
  double fpfh_voxel = MethodSettings{}.fpfh.voxel_fraction;
  app.add_option("--fpfh-voxel", fpfh_voxel,
                 "Voxel of fpfh+gicp, a fraction of the target's bounding-box diagonal")
      ->check(CLI::Range(0.001, 0.5))
      ->capture_default_str();
  cli::HypothesisFlags hypotheses;
  hypotheses.Add(app);
  bool wrong_part = false;
  app.add_flag("--wrong-part", wrong_part,
               "r3pm methods: also register each scan against the previous pair's part and count "
               "rejections");
  bool generated_pose_only = false;
  app.add_flag("--generated-pose-only", generated_pose_only,
               "p1/p1-partial/p2: do not look for the parts' self-symmetries; success is then "
               "against the generated "
               "pose alone");
  IdentificationBenchSettings identification;
  std::string library_sizes = "10,30,100";
  app.add_option("--library-sizes", library_sizes,
                 "identification: library sizes, comma-separated (each at least the bundled "
                 "parts' count)")
      ->capture_default_str();
  app.add_option("--queries", identification.queries,
                 "identification: frames of library parts per library size")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  app.add_option("--unknown-queries", identification.unknown_queries,
                 "identification: frames of parts in no library, per library size")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  app.add_option("--shortlist", identification.identification.shortlist,
                 "identification: candidates registered in full, at most")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--identify-budget-ms", identification.identification.budget_ms,
                 "identification: time budget of one identification")
      ->check(CLI::Range(0.0, 600000.0))
      ->capture_default_str();
  app.add_option("--identify-accept-score", identification.identification.accept_score,
                 "identification: the answer's least verification score")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--library-first-seed", identification.library_first_seed,
                 "identification: procedural seed of the library's first extra part")
      ->capture_default_str();
  app.add_option("--unknown-first-seed", identification.unknown_first_seed,
                 "identification: procedural seed of the first part in no library")
      ->capture_default_str();
  InspectionCheckSettings inspection_check;
  std::string defects_text = "none,shifted_face,missing_hole,bent_flange";
  app.add_option("--defects", defects_text, "inspection: defects checked, comma-separated")
      ->capture_default_str();
  app.add_option("--noise-mm", inspection_check.noise_mm, "inspection: the scanner's depth noise")
      ->check(CLI::Range(0.0, 5.0))
      ->capture_default_str();
  app.add_option("--views", inspection_check.views, "inspection: scanner views from above")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  app.add_option("--inspection-tolerance", inspection_check.tolerance,
                 "inspection: a point is out of tolerance beyond this, mm")
      ->check(CLI::Range(0.001, 10.0))
      ->capture_default_str();
  app.add_option("--json", json_path, "Write the JSON report here");
  app.add_option("--markdown", md_path, "Write the Markdown table here");
  app.add_option("--dump", dump_dir,
                 "Write the first pair (source, target, r3pm+gicp result) as PLY here");
  std::string export_dir;
  app.add_option("--export-pairs", export_dir,
                 "Write every pair as PLY and each method's estimate (pairs.json) here");
  CLI11_PARSE(app, argc, argv);

  try {
    std::vector<Method> methods;
    for (const auto& m : SplitList(methods_text)) methods.push_back(MethodFromString(m));
    // Report in the canonical order, whatever order the flag lists.
    std::vector<Method> ordered;
    for (Method m : AllMethods())
      if (std::find(methods.begin(), methods.end(), m) != methods.end()) ordered.push_back(m);
    if (ordered.empty()) throw Error(ErrorCode::kInvalidArgument, "--methods names no method");

    const LoadedModel loaded = LoadModelOrDefault(model, model == default_model);
    if (loaded.is_default_initialisation)
      std::cerr << "r3pm-bench: " << model << " not found; using the untrained seed-0 network\n";
    const Registrar registrar(loaded.net);
    MethodSettings settings;
    settings.r3pm.threads = threads;
    settings.r3pm.points = points;
    settings.r3pm.iterations = iterations;
    settings.fpfh.max_iterations = fpfh_iterations;
    settings.fpfh.voxel_fraction = fpfh_voxel;
    settings.open3d.threads = threads;
    settings.r3pm.hypotheses = hypotheses.Resolve();
    ValidateOptions(settings.r3pm);

    const auto start = std::chrono::steady_clock::now();
    if (protocol == "identification") {
      identification.bundled_dir = data;
      identification.library_sizes.clear();
      for (const std::string& size : SplitList(library_sizes))
        identification.library_sizes.push_back(std::stoi(size));
      std::sort(identification.library_sizes.begin(), identification.library_sizes.end());
      identification.identification.registration = settings.r3pm;
      identification.build_threads = threads;
      const IdentificationReport report =
          RunIdentificationBench(identification, registrar, loaded.net.get());
      const std::string command = CommandLine(argc, argv);
      const std::string markdown = ToMarkdown(report, command);
      WriteReport(markdown, ToJson(report, command), json_path, md_path);
      return 0;
    }
    if (protocol == "inspection") {
      int count = 0;
      if (!ParseGenerated(data, &inspection_check.first_seed, &count))
        throw Error(ErrorCode::kInvalidArgument,
                    "--protocol inspection: --data must be generated[:FIRST[:COUNT]]");
      inspection_check.parts = count;
      inspection_check.defects.clear();
      for (const std::string& d : SplitList(defects_text))
        inspection_check.defects.push_back(PartDefectFromString(d));
      std::sort(inspection_check.defects.begin(), inspection_check.defects.end());
      inspection_check.max_rotation_deg = rotation;
      inspection_check.registration = settings.r3pm;
      inspection_check.build_threads = threads;
      const InspectionCheckReport report =
          RunInspectionCheck(inspection_check, registrar, loaded.net.get());
      const std::string command = CommandLine(argc, argv);
      const std::string markdown = ToMarkdown(report, inspection_check, command);
      WriteReport(markdown, ToJson(report, inspection_check, command), json_path, md_path);
      return 0;
    }
    std::vector<uint64_t> seed_list;
    for (int s = 1; s <= seeds; ++s) seed_list.push_back(static_cast<uint64_t>(s));
    const std::vector<BenchPair> pairs = BuildPairs(protocol, data, classes, seed_list, limit,
                                                    rotation, threads, !generated_pose_only);
    std::cerr << "r3pm-bench: " << pairs.size() << " " << protocol << " pairs, methods "
              << methods_text << "\n";

    std::vector<PairScore> scores;
    NetWorkspace workspace;
    const auto bench_start = std::chrono::steady_clock::now();
    std::optional<PreparedTarget> previous;  // the wrong part of --wrong-part, and its shape
    std::optional<PairExport> exported;
    if (!export_dir.empty()) exported.emplace(export_dir);
    std::string previous_shape;
    for (size_t i = 0; i < pairs.size(); ++i) {
      const BenchPair& pair = pairs[i];
      PreparedTarget target = PrepareTarget(pair, ordered, loaded.net.get(), settings);
      const TruthFit truth = GroundTruthFit(pair, target.tree);
      if (exported) exported->Add(i, pair, PairSeed(0, i));
      for (Method m : ordered) {
        const MethodRun run =
            RunMethod(m, pair, target, registrar, settings, workspace, PairSeed(0, i));
        scores.push_back(ScorePair(pair, target.tree, truth, run, m));
        if (exported) exported->Estimate(m, run);
        if (wrong_part && previous && previous->cad && previous_shape != pair.shape &&
            (m == Method::kR3pm || m == Method::kR3pmGicp)) {
          const MethodRun other =
              RunMethod(m, pair, *previous, registrar, settings, workspace, PairSeed(0, i));
          scores.back().wrong_part_verdict = other.error.empty() ? other.verdict : "rejected";
          scores.back().wrong_part_score = other.verdict_score;
        }
        if (i == 0 && m == Method::kR3pmGicp && !dump_dir.empty())
          DumpPair(dump_dir, pair, run.transform);
      }
      if (wrong_part) previous = std::move(target), previous_shape = pair.shape;
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
      if ((i + 1) % 10 == 0 || i + 1 == pairs.size()) {
        const double eta =
            elapsed / static_cast<double>(i + 1) * static_cast<double>(pairs.size() - i - 1);
        std::cerr << "  " << i + 1 << "/" << pairs.size() << " pairs, " << std::fixed
                  << std::setprecision(0) << elapsed << " s, ETA " << eta << " s\n";
      }
    }

    std::vector<MethodReport> reports;
    for (Method m : ordered) {
      std::vector<PairScore> mine;
      for (const auto& s : scores)
        if (s.method == ToString(m)) mine.push_back(s);
      reports.push_back({ToString(m), Summarize(mine, seeds)});
    }
    RunInfo info;
    info.protocol = protocol;
    info.data = data;
    info.model = model;
    info.model_version = loaded.net->weights().model_version;
    info.pairs = static_cast<int>(pairs.size());
    info.seeds = seeds;
    info.threads = threads;
    info.network_points = static_cast<long>(points);
    info.max_rotation_deg = rotation;
    info.command = CommandLine(argc, argv);
    info.symmetric_pairs =
        static_cast<int>(std::count_if(pairs.begin(), pairs.end(), [](const BenchPair& p) {
          return p.ground_truth.size() > 1 || p.symmetry_axis.has_value();
        }));
    info.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string markdown = ToMarkdown(info, reports);
    if (exported) exported->Write(info.command);
    WriteReport(markdown, ToJson(info, reports, scores), json_path, md_path);
  } catch (const std::exception& e) {
    std::cerr << "r3pm-bench: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
