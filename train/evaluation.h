#pragma once
// r3pm-train --eval: scores a weights file with the runtime pipeline (Eigen
// network, then optionally GICP) on pairs from held-out shapes.

#include <filesystem>
#include <string>

#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/shape_pool.h"

namespace r3pm::train {

struct EvaluationSummary {
  int pairs = 0;
  double rre_mean = 0, rre_median = 0, rte_mean = 0, success_rate = 0;
  double ms_median = 0;
};

struct EvaluationReport {
  EvaluationSummary network;       // R3PM-Net alone
  EvaluationSummary network_gicp;  // R3PM-Net + GICP (the product)
};

EvaluationReport Evaluate(const std::filesystem::path& model, const ShapePool& pool,
                          const PairSettings& pairs, int count, uint64_t seed, int iterations,
                          Eigen::Index points, int threads);

}  // namespace r3pm::train
