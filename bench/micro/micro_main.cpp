// r3pm-micro: micro-benchmarks of every pipeline stage at N = 256, 512, 1024, 2048.
//   r3pm-micro [--benchmark_filter=REGEX] [--benchmark_repetitions=5
//               --benchmark_report_aggregates_only=true] [other Google Benchmark flags]
// FLOPS is the achieved rate of a network stage, of_peak its fraction of the
// sgemm_peak measured first in the same run (single thread throughout).

#include <benchmark/benchmark.h>

#include <exception>
#include <iostream>

#include "micro_benchmarks.h"

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  try {
    r3pm::micro::MicroWorld world;
    if (world.untrained()) std::cerr << "warning: " << world.model_description() << "\n";
    benchmark::AddCustomContext("r3pm_model", world.model_description());
    benchmark::AddCustomContext(
        "r3pm_setup",
        "1 thread per stage; N source points vs. M = N CAD points (angle_bracket); "
        "K = 5 coarse iterations");
    r3pm::micro::PeakRecord peak;
    r3pm::micro::RegisterNetworkBenchmarks(world, peak);
    r3pm::micro::RegisterPipelineBenchmarks(world);
    r3pm::micro::RegisterHypothesesBenchmarks(world);
    benchmark::RunSpecifiedBenchmarks();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
