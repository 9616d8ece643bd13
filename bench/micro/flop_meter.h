#pragma once
// FLOP counts of the network stages (ARCHITECTURE §8) and the counters that put
// their achieved rate next to the SGEMM peak measured in the same process.

#include <benchmark/benchmark.h>

#include "r3pm/net/features.h"
#include "r3pm/net/param_net.h"

namespace r3pm::micro {

// Multiply-adds of the linear layers, counted as 2 FLOPs each; ReLU, GroupNorm,
// bias and max-pool are left out (a few FLOPs per activation, < 1 %).
double LinearFlops(const std::vector<LinearLayer>& layers, Eigen::Index columns);
double PhiFlops(const PhiNet& phi, Eigen::Index points);
double ParamNetFlops(const ParamNet& net, Eigen::Index source_points, Eigen::Index cad_points);
// The GEMM F_x^T F_y; the squared norms are O((N + M) D) and left out.
double AffinityFlops(Eigen::Index feature_dim, Eigen::Index source_points, Eigen::Index cad_points);
// y_hat = M Y^T and the row sums of M: an N x M x 4 product.
double CorrespondenceFlops(Eigen::Index source_points, Eigen::Index cad_points);

// The best single-precision GEMM rate measured so far in this process (FLOP per
// CPU second); 0 until the peak benchmark has run (it is registered first).
struct PeakRecord {
  double flops_per_second = 0;
};

// Times the benchmark loop on this thread's CPU clock, the clock Google
// Benchmark's rates use, and sets the counters on Finish():
//   FLOP      per iteration
//   FLOPS     achieved rate (kIsRate)
//   of_peak   FLOPS / the recorded peak, when there is one
class FlopMeter {
 public:
  FlopMeter(benchmark::State& state, double flops_per_iteration);
  // Returns the achieved FLOP per CPU second.
  double Finish(const PeakRecord* peak);

 private:
  benchmark::State& state_;
  double flops_;
  double start_cpu_s_;
};

}  // namespace r3pm::micro
