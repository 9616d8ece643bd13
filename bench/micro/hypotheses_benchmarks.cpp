// The hypotheses stage's parts on a simulated depth-camera frame of the bundled
// bracket (the simulator's defaults, seed 1): building the verifier, scoring a
// pose as a probe and in full, one probe's short GICP run, the network's
// farthest-point sample, and the whole
// Registrar call on the frame.

#include "micro_benchmarks.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/hypotheses/verification.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/synth/depth_camera.h"

namespace r3pm::micro {
namespace {

// The frame and its truth in the normalized frames the stage works in.
struct FrameInputs {
  Points scan;            // verification sample (4096), normalized scan frame
  Points fine;            // GICP sample (1024)
  Eigen::Matrix4f truth;  // normalized scan -> normalized CAD
  Eigen::Vector3f sensor;
  PointCloud frame;  // as the camera gave it
};

const FrameInputs& Frame(MicroWorld& world) {
  static const FrameInputs inputs = [&] {
    const CadModel& cad = *world.Inputs(512).cad;
    FrameInputs in;
    const DepthFrame frame =
        SimulateDepthFrame(ReadMesh(world.cad_dir() / "angle_bracket.ply"), {}, 1);
    in.frame = frame.cloud;
    const Eigen::Matrix4d n = SimilarityMatrix(cad.normalization);
    const Points normalized = TransformPoints(n, frame.cloud.points);
    PointCloud cloud;
    cloud.points = normalized;
    in.scan = Subsample(cloud, 4096, SubsampleMethod::kRandom, 1).points;
    in.fine = Subsample(cloud, 1024, SubsampleMethod::kRandom, 2).points;
    in.truth =
        (n * InverseRigid(frame.camera_from_part) * SimilarityMatrix(cad.normalization.Inverse()))
            .cast<float>();
    in.sensor = cad.normalization.translation;
    return in;
  }();
  return inputs;
}

void VerifierBuild(benchmark::State& state, MicroWorld& world) {
  const FrameInputs& in = Frame(world);
  const CadModel& cad = *world.Inputs(512).cad;
  for (auto _ : state) {
    const Verifier verifier(in.scan, cad, in.sensor, 0.02, 256);
    benchmark::DoNotOptimize(verifier.tau());
  }
}

void VerificationScore(benchmark::State& state, MicroWorld& world) {
  const FrameInputs& in = Frame(world);
  const CadModel& cad = *world.Inputs(512).cad;
  const Verifier verifier(in.scan, cad, in.sensor, 0.02, 256);
  const auto detail = state.range(0) == 0 ? Verifier::Detail::kProbe : Verifier::Detail::kFull;
  double score = 0;
  for (auto _ : state) {
    score = verifier.Score(in.truth, detail).score;
    benchmark::DoNotOptimize(score);
  }
  state.counters["score"] = score;
  state.counters["viewpoint"] = verifier.has_viewpoint();
}

// From the truth shifted by 0.05 along the CAD's long axis, 10 iterations, as the
// search probes; with PCL's BFGS (solver 0) or Gauss-Newton steps (solver 1).
void HypothesisProbe(benchmark::State& state, MicroWorld& world) {
  const FrameInputs& in = Frame(world);
  const CadModel& cad = *world.Inputs(512).cad;
  FineSettings settings;
  settings.max_iterations = 10;
  settings.gicp_solver = state.range(1) == 0 ? GicpSolver::kBfgs : GicpSolver::kGaussNewton;
  const auto source =
      FineSource::Build(in.fine.leftCols(static_cast<Eigen::Index>(state.range(0))), settings);
  Eigen::Matrix4f start = in.truth;
  start.topRightCorner<3, 1>() += 0.05f * cad.principal_axes.col(2);
  FineResult r;
  for (auto _ : state) {
    r = RefineAlignment(*source, *cad.fine_target, start, settings);
    benchmark::DoNotOptimize(r.transform.data());
  }
  state.counters["iterations"] = r.iterations;
  state.counters["rre_deg"] = RotationErrorDeg(r.transform.topLeftCorner<3, 3>().cast<double>(),
                                               in.truth.topLeftCorner<3, 3>().cast<double>());
  // What the CAD's correspondence grid holds (20 bytes each).
  state.counters["grid_entries"] = static_cast<double>(cad.fine_target->grid().entries());
}

// The network's sample as the registrar draws it: 512 of 4096 frame points.
void FarthestPoints(benchmark::State& state, MicroWorld& world) {
  const FrameInputs& in = Frame(world);
  const Points pool = in.frame.points.leftCols(std::min<Eigen::Index>(4096, in.frame.size()));
  for (auto _ : state) {
    const std::vector<Eigen::Index> picked = FarthestPointIndices(pool, 512, 1);
    benchmark::DoNotOptimize(picked.data());
  }
}

void RegistrarOnFrame(benchmark::State& state, MicroWorld& world) {
  const FrameInputs& in = Frame(world);
  const CadModel& cad = *world.Inputs(512).cad;
  const Registrar registrar(world.shared_net());
  RegistrationOptions options;
  options.threads = kThreads;
  NetWorkspace workspace;
  StageTimes sum;
  int hypotheses = 0;
  for (auto _ : state) {
    const RegistrationResult r = registrar.Register(in.frame, cad, options, &workspace);
    sum.coarse_ms += r.times.coarse_ms;
    sum.hypotheses_ms += r.times.hypotheses_ms;
    sum.fine_ms += r.times.fine_ms;
    sum.evaluate_ms += r.times.evaluate_ms;
    hypotheses += r.record.hypotheses;
  }
  const auto average = benchmark::Counter::kAvgIterations;
  state.counters["coarse_ms"] = benchmark::Counter(sum.coarse_ms, average);
  state.counters["hypotheses_ms"] = benchmark::Counter(sum.hypotheses_ms, average);
  state.counters["fine_ms"] = benchmark::Counter(sum.fine_ms, average);
  state.counters["evaluate_ms"] = benchmark::Counter(sum.evaluate_ms, average);
  state.counters["hypotheses"] = benchmark::Counter(hypotheses, average);
}

}  // namespace

void RegisterHypothesesBenchmarks(MicroWorld& world) {
  auto bind = [&](auto stage) { return [&world, stage](benchmark::State& s) { stage(s, world); }; };
  benchmark::RegisterBenchmark("verifier_build", bind(VerifierBuild))
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("verification_score", bind(VerificationScore))
      ->ArgName("full")
      ->Arg(0)
      ->Arg(1)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("hypothesis_probe", bind(HypothesisProbe))
      ->ArgNames({"points", "solver"})
      ->ArgsProduct({{128, 256, 1024}, {0, 1}})
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("farthest_points", bind(FarthestPoints))
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("registrar_depth_frame", bind(RegistrarOnFrame))
      ->Unit(benchmark::kMillisecond);
}

}  // namespace r3pm::micro
