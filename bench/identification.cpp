#include "bench/identification.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "bench/bench_pair.h"
#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/common/random.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/depth_camera.h"

namespace r3pm::bench {
namespace {

using Json = nlohmann::ordered_json;

std::string PartId(uint64_t seed) {
  return "part-" + std::to_string(seed);
}

// Nearest-rank percentile, as the registration protocols report it.
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

// A frame of `mesh` (mm) from the P4 simulator's defaults; a draw that sees
// nothing of the part (too small, too far) is redrawn.
DepthFrame Frame(const TriangleMesh& mesh, uint64_t seed) {
  for (uint64_t attempt = 0;; ++attempt) {
    try {
      return SimulateDepthFrame(mesh, DepthCameraSettings{}, seed + attempt);
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kFailedPrecondition || attempt == 8) throw;
    }
  }
}

std::vector<TriangleMesh> GeneratedParts(uint64_t first, int count, int threads) {
  std::vector<TriangleMesh> meshes(static_cast<size_t>(std::max(count, 0)));
  ParallelFor(static_cast<std::ptrdiff_t>(meshes.size()), threads,
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i)
                  meshes[static_cast<size_t>(i)] =
                      GenerateRandomPart(first + static_cast<uint64_t>(i));
              });
  return meshes;
}

std::string Percent(double share) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * share << " %";
  return s.str();
}

std::string Ms(double ms) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(0) << ms;
  return s.str();
}

}  // namespace

IdentificationReport RunIdentificationBench(const IdentificationBenchSettings& settings,
                                            const Registrar& registrar, const R3pmNet* net) {
  if (settings.library_sizes.empty())
    throw Error(ErrorCode::kInvalidArgument, "identification: no library sizes given");
  if (settings.queries < 0 || settings.unknown_queries < 0 ||
      settings.queries + settings.unknown_queries == 0)
    throw Error(ErrorCode::kInvalidArgument, "identification: no queries asked for");
  IdentificationReport report;
  const Stopwatch build;
  CadLibrarySettings cad_settings;
  cad_settings.threads = settings.build_threads;
  CadLibrary library = CadLibrary::LoadDirectory(settings.bundled_dir, net, cad_settings);
  std::vector<std::string> order = library.ids();  // the bundled parts first, by name
  report.bundled_parts = static_cast<int>(order.size());
  const int largest =
      *std::max_element(settings.library_sizes.begin(), settings.library_sizes.end());
  for (const int size : settings.library_sizes)
    if (size < report.bundled_parts)
      throw Error(ErrorCode::kInvalidArgument,
                  "identification: library size " + std::to_string(size) + " is below the " +
                      std::to_string(report.bundled_parts) + " bundled parts");

  // Meshes of every library part (the frames are taken of them) and the extra models.
  std::vector<TriangleMesh> meshes;
  for (const std::string& id : order) meshes.push_back(ReadMesh(library.Get(id).source));
  const int extra = largest - report.bundled_parts;
  std::vector<TriangleMesh> generated =
      GeneratedParts(settings.library_first_seed, extra, settings.build_threads);
  std::vector<std::shared_ptr<const CadModel>> models(generated.size());
  CadLibrarySettings per_model = cad_settings;
  per_model.threads = 1;
  ParallelFor(static_cast<std::ptrdiff_t>(generated.size()), settings.build_threads,
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i)
                  models[static_cast<size_t>(i)] = CadLibrary::BuildModel(
                      PartId(settings.library_first_seed + static_cast<uint64_t>(i)),
                      generated[static_cast<size_t>(i)], net, per_model);
              });
  for (size_t i = 0; i < models.size(); ++i) {
    order.push_back(models[i]->id);
    library.Add(models[i]);
    meshes.push_back(std::move(generated[i]));
  }
  const std::vector<TriangleMesh> unknown =
      GeneratedParts(settings.unknown_first_seed, settings.unknown_queries, settings.build_threads);
  report.library_build_s = build.ElapsedMs() / 1000.0;
  std::cerr << "r3pm-bench: library of " << order.size() << " parts built in " << std::fixed
            << std::setprecision(1) << report.library_build_s << " s\n";

  NetWorkspace workspace;
  for (const int size : settings.library_sizes) {
    IdentificationOptions options = settings.identification;
    options.candidates.assign(order.begin(), order.begin() + size);
    const auto run = [&](const DepthFrame& depth, bool known, const std::string& truth) {
      const PointCloud& frame = depth.cloud;
      const IdentificationResult r = Identify(registrar, frame, library, options, &workspace);
      IdentificationQuery q;
      q.library_size = size;
      q.known = known;
      q.truth = truth;
      q.answer = r.cad_id.value_or("");
      q.correct = known ? q.answer == truth : q.answer.empty();
      q.points = frame.size();
      q.total_ms = r.total_ms;
      q.prune_ms = r.prune_ms;
      q.register_ms = r.register_ms;
      // Shape order: registered and not-reached ones were shortlisted in it;
      // their place among themselves is by distance.
      std::vector<const CandidateResult*> by_shape;
      for (const CandidateResult& c : r.candidates) {
        if (c.stage != CandidateStage::kPrunedBySize) by_shape.push_back(&c);
        if (c.registration) {
          if (q.registered == 0) q.best = c.cad_id, q.best_score = c.registration->verdict.score;
          if (q.registered == 1) q.second_score = c.registration->verdict.score;
          ++q.registered;
        }
      }
      std::stable_sort(by_shape.begin(), by_shape.end(), [](const auto* a, const auto* b) {
        return a->shape_distance < b->shape_distance;
      });
      for (size_t i = 0; i < by_shape.size(); ++i)
        if (by_shape[i]->cad_id == truth) q.truth_rank = static_cast<int>(i);
      constexpr size_t kNearestListed = 6;
      for (size_t i = 0; i < std::min(by_shape.size(), kNearestListed); ++i)
        q.nearest.emplace_back(by_shape[i]->cad_id, by_shape[i]->shape_distance);
      if (known) {
        RegistrationOptions at_truth = options.registration;
        at_truth.coarse = CoarseMethod::kNone;
        at_truth.initial_guess = InverseRigid(depth.camera_from_part);
        at_truth.hypotheses.sources = 0;
        at_truth.deadline.reset();
        try {
          q.truth_score =
              registrar.Register(frame, library.Get(truth), at_truth, &workspace).verdict.score;
        } catch (const Error&) {
          q.truth_score = 0;
        }
      }
      report.queries.push_back(q);
    };
    for (int i = 0; i < settings.queries; ++i) {
      const uint64_t seed = PairSeed(static_cast<uint64_t>(size), static_cast<size_t>(i));
      const auto part = static_cast<size_t>(Rng(seed).UniformInt(0, size - 1));
      run(Frame(meshes[part], seed), true, order[part]);
    }
    for (int i = 0; i < settings.unknown_queries; ++i)
      run(Frame(unknown[static_cast<size_t>(i)], PairSeed(0, static_cast<size_t>(i))), false,
          PartId(settings.unknown_first_seed + static_cast<uint64_t>(i)));

    IdentificationSummary s;
    s.library_size = size;
    std::vector<double> total, prune, registration, known_ms, unknown_ms;
    int top1 = 0, wrong = 0, shortlisted = 0, rejected = 0, fitting = 0, fitting_top1 = 0;
    const double accept = options.registration.hypotheses.accept_score;
    for (const IdentificationQuery& q : report.queries) {
      if (q.library_size != size) continue;
      total.push_back(q.total_ms);
      prune.push_back(q.prune_ms);
      registration.push_back(q.register_ms);
      (q.known ? known_ms : unknown_ms).push_back(q.total_ms);
      if (q.known) {
        ++s.known;
        top1 += q.correct;
        fitting += q.truth_score >= accept;
        fitting_top1 += q.truth_score >= accept && q.correct;
        wrong += !q.correct && !q.answer.empty();
        shortlisted += q.truth_rank >= 0 && q.truth_rank < options.shortlist;
      } else {
        ++s.unknown;
        rejected += q.correct;
      }
    }
    const auto share = [](int n, int of) { return of > 0 ? static_cast<double>(n) / of : 0.0; };
    s.top1 = share(top1, s.known);
    s.wrong = share(wrong, s.known);
    s.truth_shortlisted = share(shortlisted, s.known);
    s.unknown_rejected = share(rejected, s.unknown);
    s.truth_fits = share(fitting, s.known);
    s.top1_of_fitting = share(fitting_top1, fitting);
    s.known_ms_median = Percentile(known_ms, 50);
    s.unknown_ms_median = Percentile(unknown_ms, 50);
    s.ms_median = Percentile(total, 50);
    s.ms_p90 = Percentile(total, 90);
    s.prune_ms_median = Percentile(prune, 50);
    s.register_ms_median = Percentile(registration, 50);
    report.sizes.push_back(s);
    std::cerr << "  library " << size << ": top-1 " << Percent(s.top1) << ", unknown rejected "
              << Percent(s.unknown_rejected) << ", median " << Ms(s.ms_median) << " ms\n";
  }
  return report;
}

std::string ToMarkdown(const IdentificationReport& report, const std::string& command) {
  std::ostringstream out;
  out << "# r3pm-bench identification\n\n`" << command << "`\n\n"
      << "| library | known | top-1 | wrong part | truth shortlisted | truth fits | top-1 where "
         "it fits | unknown | unknown rejected | ms median / p90 | known / unknown ms median | "
         "prune ms median |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const IdentificationSummary& s : report.sizes)
    out << "| " << s.library_size << " | " << s.known << " | " << Percent(s.top1) << " | "
        << Percent(s.wrong) << " | " << Percent(s.truth_shortlisted) << " | "
        << Percent(s.truth_fits) << " | " << Percent(s.top1_of_fitting) << " | " << s.unknown
        << " | " << Percent(s.unknown_rejected) << " | " << Ms(s.ms_median) << " / " << Ms(s.ms_p90)
        << " | " << Ms(s.known_ms_median) << " / " << Ms(s.unknown_ms_median) << " | " << std::fixed
        << std::setprecision(1) << s.prune_ms_median << " |\n";
  out << "\nLibrary: " << report.bundled_parts << " bundled parts + procedural parts, built in "
      << std::fixed << std::setprecision(1) << report.library_build_s
      << " s. \"truth fits\": the truth's part registered from the true pose reaches "
         "accept_score (a registration can confirm it at all).\n";
  return out.str();
}

nlohmann::ordered_json ToJson(const IdentificationReport& report, const std::string& command) {
  Json j = {{"protocol", "identification"},
            {"command", command},
            {"bundled_parts", report.bundled_parts},
            {"library_build_s", report.library_build_s}};
  Json& sizes = j["sizes"] = Json::array();
  for (const IdentificationSummary& s : report.sizes)
    sizes.push_back({{"library_size", s.library_size},
                     {"known_queries", s.known},
                     {"unknown_queries", s.unknown},
                     {"top1", s.top1},
                     {"wrong_part", s.wrong},
                     {"truth_shortlisted", s.truth_shortlisted},
                     {"truth_fits", s.truth_fits},
                     {"top1_of_fitting", s.top1_of_fitting},
                     {"unknown_rejected", s.unknown_rejected},
                     {"time_ms_median", s.ms_median},
                     {"time_ms_p90", s.ms_p90},
                     {"known_ms_median", s.known_ms_median},
                     {"unknown_ms_median", s.unknown_ms_median},
                     {"prune_ms_median", s.prune_ms_median},
                     {"register_ms_median", s.register_ms_median}});
  Json& queries = j["per_query"] = Json::array();
  for (const IdentificationQuery& q : report.queries)
    queries.push_back({{"library_size", q.library_size},
                       {"known", q.known},
                       {"truth", q.truth},
                       {"answer", q.answer},
                       {"correct", q.correct},
                       {"truth_rank", q.truth_rank},
                       {"registered", q.registered},
                       {"best", q.best},
                       {"best_score", q.best_score},
                       {"second_score", q.second_score},
                       {"truth_score", q.truth_score},
                       {"points", q.points},
                       {"nearest", q.nearest},
                       {"total_ms", q.total_ms},
                       {"prune_ms", q.prune_ms},
                       {"register_ms", q.register_ms}});
  return j;
}

}  // namespace r3pm::bench
