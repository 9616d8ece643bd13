// The stages around the network: GICP refinement, the retry's global
// hypotheses, loading the CAD library, and a whole Registrar::Register call as a
// server worker makes it.

#include "micro_benchmarks.h"
#include "r3pm/geometry/face_orientations.h"
#include "r3pm/geometry/self_symmetry.h"
#include "r3pm/geometry/translation_vote.h"
#include "r3pm/net/context_hypotheses.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm::micro {
namespace {

// From the network's estimate, against the CAD model's cached GICP target
// (4096 points); the N source points get their covariances on every call.
void Gicp(benchmark::State& state, MicroWorld& world) {
  const StageInputs& in = world.Inputs(state.range(0));
  const FineSettings settings;
  double iterations = 0;
  for (auto _ : state) {
    FineResult result = RefineAlignment(in.fine_source, *in.cad->fine_target, in.coarse, settings);
    iterations += result.iterations;
    benchmark::DoNotOptimize(result.transform.data());
  }
  state.counters["gicp_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}

// The fine-stage retry's global starts (its defaults) from the N scan points'
// and the M = N CAD points' local-context descriptors; skipped for a model without them.
void GlobalHypotheses(benchmark::State& state, MicroWorld& world) {
  const StageInputs& in = world.Inputs(state.range(0));
  NetWorkspace workspace;
  const CoarseResult coarse =
      world.net().Register(in.source, in.cad->network_points, in.cad->network_features,
                           kCoarseIterations, workspace, kThreads);
  const Eigen::Index dim = coarse.source_context.rows();
  if (dim == 0) {
    state.SkipWithError("the model has no local-context branch");
    return;
  }
  const Eigen::MatrixXf cad_context = in.cad->network_features.bottomRows(dim);
  double hypotheses = 0;
  for (auto _ : state) {
    const std::vector<PoseHypothesis> found =
        ContextHypotheses(in.source, coarse.source_context, in.cad->network_points, cad_context);
    hypotheses += static_cast<double>(found.size());
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["hypotheses"] = benchmark::Counter(hypotheses, benchmark::Counter::kAvgIterations);
}

// The retry's translation vote as it runs there: the scan's GICP points at the
// network's estimate against the CAD's 4096-point fine sample, cells of half the
// correspondence distance, twice the default voted starts as peaks. It does not
// depend on N.
// With `cluttered` (range 1 = 1), a third of the scan points lie on a support
// plane three times the part's width, as a depth frame cropped loosely around
// the part delivers: the vote space is then wider than the part.
void TranslationVote(benchmark::State& state, MicroWorld& world) {
  const StageInputs& in = world.Inputs(state.range(0));
  Points moved = (in.coarse.topLeftCorner<3, 3>() * in.fine_source).colwise() +
                 in.coarse.topRightCorner<3, 1>();
  if (state.range(1) == 1) {
    const Eigen::Vector3f low = moved.rowwise().minCoeff(), high = moved.rowwise().maxCoeff();
    const Eigen::Vector3f centre = 0.5f * (low + high), side = 3.0f * (high - low);
    for (Eigen::Index i = 0; i < moved.cols(); i += 3) {
      const float u = static_cast<float>((i * 7919) % 1000) / 1000.0f - 0.5f;
      const float v = static_cast<float>((i * 104729) % 1000) / 1000.0f - 0.5f;
      moved.col(i) << centre.x() + u * side.x(), centre.y() + v * side.y(), low.z();
    }
  }
  TranslationVoteOptions options;
  options.cell = 0.5 * FineSettings{}.max_correspondence_distance;
  options.max_peaks = 6;  // twice the translation-votes source's starts
  size_t peaks = 0;
  for (auto _ : state) {
    const std::vector<TranslationPeak> found =
        VoteTranslations(moved, in.cad->fine_points, options);
    peaks = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["peaks"] = static_cast<double>(peaks);
}

// The retry's orientation hypotheses as it forms them: the face directions of
// the scan's GICP points (normals fitted to 32 neighbours each) paired with the
// CAD's, which the library finds once at load. Each hypothesis then costs a
// translation vote (above) and two fitness checks. It does not depend on N.
void FaceOrientations(benchmark::State& state, MicroWorld& world) {
  const StageInputs& in = world.Inputs(state.range(0));
  size_t hypotheses = 0;
  for (auto _ : state) {
    const std::vector<Eigen::Matrix3f> found = FaceOrientationHypotheses(
        DominantFaceDirections(in.fine_source, kScanFaceDirections), in.cad->face_directions);
    hypotheses = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["hypotheses"] = static_cast<double>(hypotheses);
}

// The CAD library's symmetry search on the bracket's fine sample (CAD units),
// part of every model's load; it does not depend on N.
void CadSymmetry(benchmark::State& state, MicroWorld& world) {
  const CadModel& cad = *world.Inputs(state.range(0)).cad;
  const Points sample = cad.normalization.Inverse().Apply(cad.fine_points);
  size_t found = 0;
  for (auto _ : state) {
    const SelfSymmetry s = FindSelfSymmetries(sample, {.size_slack = 0.002});
    found = s.transforms.size();
    benchmark::DoNotOptimize(found);
  }
  state.counters["points"] = static_cast<double>(sample.cols());
  state.counters["rotations"] = static_cast<double>(found);
}

// The bundled library as the server loads it at start-up, with M = N network points.
void CadLibraryLoad(benchmark::State& state, MicroWorld& world) {
  CadLibrarySettings settings;
  settings.network_points = state.range(0);
  settings.threads = kThreads;
  size_t models = 0;
  for (auto _ : state) {
    const CadLibrary library = CadLibrary::LoadDirectory(world.cad_dir(), &world.net(), settings);
    models = library.size();
    benchmark::DoNotOptimize(models);
  }
  state.counters["models"] = static_cast<double>(models);
}

// The sample scan (all its points), N network points, the service's defaults
// otherwise; one NetWorkspace reused across calls as a worker keeps it.
void RegistrarRegister(benchmark::State& state, MicroWorld& world) {
  const StageInputs& in = world.Inputs(state.range(0));
  const Registrar registrar(world.shared_net());
  RegistrationOptions options;
  options.points = state.range(0);
  options.threads = kThreads;
  NetWorkspace workspace;
  StageTimes sum;
  for (auto _ : state) {
    const RegistrationResult result =
        registrar.Register(world.scan(), *in.cad, options, &workspace);
    sum.preprocess_ms += result.times.preprocess_ms;
    sum.coarse_ms += result.times.coarse_ms;
    sum.hypotheses_ms += result.times.hypotheses_ms;
    sum.fine_ms += result.times.fine_ms;
    sum.evaluate_ms += result.times.evaluate_ms;
    benchmark::DoNotOptimize(result.transform.data());
  }
  const auto average = benchmark::Counter::kAvgIterations;
  state.counters["preprocess_ms"] = benchmark::Counter(sum.preprocess_ms, average);
  state.counters["coarse_ms"] = benchmark::Counter(sum.coarse_ms, average);
  state.counters["hypotheses_ms"] = benchmark::Counter(sum.hypotheses_ms, average);
  state.counters["fine_ms"] = benchmark::Counter(sum.fine_ms, average);
  state.counters["evaluate_ms"] = benchmark::Counter(sum.evaluate_ms, average);
}

}  // namespace

void RegisterPipelineBenchmarks(MicroWorld& world) {
  auto each_n = [](benchmark::internal::Benchmark* b) {
    b->ArgName("N")->Unit(benchmark::kMillisecond);
    for (const int n : kPointCounts) b->Arg(n);
  };
  auto bind = [&](auto stage) { return [&world, stage](benchmark::State& s) { stage(s, world); }; };
  each_n(benchmark::RegisterBenchmark("gicp", bind(Gicp)));
  each_n(benchmark::RegisterBenchmark("global_hypotheses", bind(GlobalHypotheses)));
  each_n(benchmark::RegisterBenchmark("cad_library_load", bind(CadLibraryLoad)));
  benchmark::RegisterBenchmark("translation_vote", bind(TranslationVote))
      ->Args({512, 0})
      ->Args({512, 1})
      ->ArgNames({"N", "cluttered"})
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("face_orientations", bind(FaceOrientations))
      ->Arg(512)
      ->ArgName("N")
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("cad_symmetry", bind(CadSymmetry))
      ->Arg(512)
      ->ArgName("N")
      ->Unit(benchmark::kMillisecond);
  each_n(benchmark::RegisterBenchmark("registrar", bind(RegistrarRegister)));
}

}  // namespace r3pm::micro
