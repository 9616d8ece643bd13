#include "flop_meter.h"

#include <time.h>

namespace r3pm::micro {
namespace {

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

double LinearFlops(const std::vector<LinearLayer>& layers, Eigen::Index columns) {
  double multiply_adds = 0;
  for (const LinearLayer& layer : layers)
    multiply_adds += static_cast<double>(layer.in() * layer.out());
  return 2.0 * multiply_adds * static_cast<double>(columns);
}

double PhiFlops(const PhiNet& phi, Eigen::Index points) {
  return LinearFlops(phi.layers, points);
}

double ParamNetFlops(const ParamNet& net, Eigen::Index source_points, Eigen::Index cad_points) {
  // The per-point layers see N + M columns, the head one pooled vector.
  return LinearFlops(net.conv, source_points + cad_points) + LinearFlops(net.head, 1);
}

double AffinityFlops(Eigen::Index feature_dim, Eigen::Index source_points,
                     Eigen::Index cad_points) {
  return 2.0 * static_cast<double>(feature_dim * source_points * cad_points);
}

double CorrespondenceFlops(Eigen::Index source_points, Eigen::Index cad_points) {
  return 2.0 * 4.0 * static_cast<double>(source_points * cad_points);
}

FlopMeter::FlopMeter(benchmark::State& state, double flops_per_iteration)
    : state_(state), flops_(flops_per_iteration), start_cpu_s_(ThreadCpuSeconds()) {}

double FlopMeter::Finish(const PeakRecord* peak) {
  const double seconds = ThreadCpuSeconds() - start_cpu_s_;
  const double achieved =
      seconds > 0 ? flops_ * static_cast<double>(state_.iterations()) / seconds : 0.0;
  state_.counters["FLOP"] =
      benchmark::Counter(flops_, benchmark::Counter::kDefaults, benchmark::Counter::kIs1000);
  state_.counters["FLOPS"] = benchmark::Counter(
      flops_, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::kIs1000);
  if (peak != nullptr && peak->flops_per_second > 0)
    state_.counters["of_peak"] = achieved / peak->flops_per_second;
  return achieved;
}

}  // namespace r3pm::micro
