// The coarse stage piece by piece (phi, ParamNet, affinity, Sinkhorn,
// correspondences, Kabsch) and as a whole, on reused scratch buffers as a server
// worker runs them, plus the SGEMM peak they are measured against.

#include <algorithm>

#include "flop_meter.h"
#include "micro_benchmarks.h"
#include "r3pm/net/kabsch.h"
#include "r3pm/net/local_context.h"
#include "r3pm/net/matching.h"
#include "r3pm/net/scratch.h"

namespace r3pm::micro {
namespace {

void SgemmPeak(benchmark::State& state, PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n);
  Eigen::MatrixXf c(n, n);
  FlopMeter meter(state, 2.0 * static_cast<double>(n * n * n));
  for (auto _ : state) {
    // Eigen without OpenMP is single-threaded, like every stage measured here.
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  peak.flops_per_second = std::max(peak.flops_per_second, meter.Finish(nullptr));
}

void PhiForward(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  PhiScratch scratch;
  ScratchMatrix storage;
  auto features = storage.Shape(world.phi().feature_dim(), n);
  FlopMeter meter(state, PhiFlops(world.phi(), n));
  for (auto _ : state) {
    PhiFeatures(world.phi(), in.source, kThreads, scratch, features);
    benchmark::DoNotOptimize(features.data());
    benchmark::ClobberMemory();
  }
  meter.Finish(&peak);
}

void ParamNetForward(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  ParamScratch scratch;
  FlopMeter meter(state, ParamNetFlops(world.param(), n, in.cad->network_points.cols()));
  for (auto _ : state) {
    MatchParameters params =
        PredictMatchParameters(world.param(), in.source, in.cad->network_points, kThreads, scratch);
    benchmark::DoNotOptimize(params);
  }
  meter.Finish(&peak);
}

// The context variant's local descriptors (pair features + MLP + max), once per
// cloud; random weights of ContextArchitecture, whatever model the world loaded.
void LocalContext(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  static const LocalContextNet net =
      LocalContextNetFromWeights(RandomWeights(ContextArchitecture(), 1));
  Eigen::MatrixXf out(net.dim(), n);
  FlopMeter meter(state, LinearFlops(net.layers, n * net.neighbors));
  for (auto _ : state) {
    LocalContextFeatures(net, in.source, kThreads, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  meter.Finish(&peak);
}

// The inputs of the matching steps: features and parameters of the first iteration.
struct MatchInputs {
  Eigen::MatrixXf source_features;
  MatchParameters params;
  Eigen::MatrixXf log_affinity, assignment;
};

MatchInputs MakeMatchInputs(MicroWorld& world, const StageInputs& in) {
  MatchInputs m;
  m.source_features = world.net().Features(in.source, kThreads);
  m.params = PredictMatchParameters(world.param(), in.source, in.cad->network_points, kThreads);
  m.log_affinity = FeatureAffinity(m.source_features, in.cad->network_features, m.params, kThreads);
  m.assignment =
      r3pm::Sinkhorn(m.log_affinity, world.net().architecture().sinkhorn_iterations, kThreads);
  return m;
}

void Affinity(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  const MatchInputs m = MakeMatchInputs(world, in);
  const Eigen::Index cad_points = in.cad->network_features.cols();
  ScratchMatrix storage;
  auto log_affinity = storage.Shape(n, cad_points);
  FlopMeter meter(state, AffinityFlops(m.source_features.rows(), n, cad_points));
  for (auto _ : state) {
    FeatureAffinity(m.source_features, in.cad->network_features, m.params, log_affinity, kThreads);
    benchmark::DoNotOptimize(log_affinity.data());
    benchmark::ClobberMemory();
  }
  meter.Finish(&peak);
}

void SinkhornStage(benchmark::State& state, MicroWorld& world) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  const MatchInputs m = MakeMatchInputs(world, in);
  const int iterations = world.net().architecture().sinkhorn_iterations;
  ScratchMatrix storage;
  auto matrix = storage.Shape(m.log_affinity.rows(), m.log_affinity.cols());
  for (auto _ : state) {
    // Sinkhorn works in place; restoring its input is not part of the stage.
    state.PauseTiming();
    matrix = m.log_affinity;
    state.ResumeTiming();
    SinkhornInPlace(matrix, iterations, kThreads);
    benchmark::DoNotOptimize(matrix.data());
    benchmark::ClobberMemory();
  }
  // Matrix entries per second: one exp each, then two multiply-adds per iteration.
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(m.log_affinity.size()));
  state.SetLabel("items = matrix entries");
}

void Correspondence(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  const MatchInputs m = MakeMatchInputs(world, in);
  Correspondences out;
  FlopMeter meter(state, CorrespondenceFlops(n, in.cad->network_points.cols()));
  for (auto _ : state) {
    EstimateCorrespondences(m.assignment, in.cad->network_points, out);
    benchmark::DoNotOptimize(out.targets.data());
    benchmark::ClobberMemory();
  }
  meter.Finish(&peak);
}

void Kabsch(benchmark::State& state, MicroWorld& world) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  const Correspondences c =
      EstimateCorrespondences(MakeMatchInputs(world, in).assignment, in.cad->network_points);
  for (auto _ : state) {
    Eigen::Matrix4f t = WeightedKabsch(in.source, c.targets, c.weights);
    benchmark::DoNotOptimize(t.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}

// K full iterations of R3pmNet::Register: what the coarse stage of a request costs.
void CoarseNetwork(benchmark::State& state, MicroWorld& world, const PeakRecord& peak) {
  const Eigen::Index n = state.range(0);
  const StageInputs& in = world.Inputs(n);
  const Eigen::Index m = in.cad->network_points.cols();
  NetWorkspace workspace;
  const double per_iteration = PhiFlops(world.phi(), n) + ParamNetFlops(world.param(), n, m) +
                               AffinityFlops(world.net().architecture().feature_dim(), n, m) +
                               CorrespondenceFlops(n, m);
  FlopMeter meter(state, kCoarseIterations * per_iteration);
  for (auto _ : state) {
    CoarseResult result =
        world.net().Register(in.source, in.cad->network_points, in.cad->network_features,
                             kCoarseIterations, workspace, kThreads);
    benchmark::DoNotOptimize(result.transform.data());
  }
  meter.Finish(&peak);
}

}  // namespace

void RegisterNetworkBenchmarks(MicroWorld& world, PeakRecord& peak) {
  // First, so that every later benchmark can report its fraction of the peak.
  benchmark::RegisterBenchmark("sgemm_peak", [&peak](benchmark::State& s) { SgemmPeak(s, peak); })
      ->ArgName("n")
      ->Arg(1024)
      // Longer than the stages: every of_peak figure divides by this one.
      ->MinTime(1.0)
      ->Unit(benchmark::kMillisecond);
  auto each_n = [](benchmark::internal::Benchmark* b, benchmark::TimeUnit unit) {
    b->ArgName("N")->Unit(unit);
    for (const int n : kPointCounts) b->Arg(n);
  };
  auto with_peak = [&](auto stage) {
    return [&world, &peak, stage](benchmark::State& s) { stage(s, world, peak); };
  };
  auto plain = [&](auto stage) {
    return [&world, stage](benchmark::State& s) { stage(s, world); };
  };
  each_n(benchmark::RegisterBenchmark("phi_forward", with_peak(PhiForward)),
         benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("local_context", with_peak(LocalContext)),
         benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("param_net", with_peak(ParamNetForward)),
         benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("affinity", with_peak(Affinity)), benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("sinkhorn", plain(SinkhornStage)), benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("correspondences", with_peak(Correspondence)),
         benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("kabsch", plain(Kabsch)), benchmark::kMicrosecond);
  each_n(benchmark::RegisterBenchmark("coarse_network", with_peak(CoarseNetwork)),
         benchmark::kMillisecond);
}

}  // namespace r3pm::micro
