#pragma once
// The benchmark families of r3pm-micro, registered by main in this order.

#include <array>

#include "flop_meter.h"
#include "micro_world.h"

namespace r3pm::micro {

// N source points, matched against M = N CAD points.
inline constexpr std::array<int, 4> kPointCounts = {256, 512, 1024, 2048};

// sgemm_peak, phi_forward, param_net, affinity, sinkhorn, correspondences, kabsch,
// coarse_network.
void RegisterNetworkBenchmarks(MicroWorld& world, PeakRecord& peak);
// gicp, cad_library_load, registrar.
void RegisterPipelineBenchmarks(MicroWorld& world);
void RegisterHypothesesBenchmarks(MicroWorld& world);

}  // namespace r3pm::micro
