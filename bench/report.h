#pragma once
// r3pm-bench's outputs: the JSON with the stable keys of the benchmark issue
// (plus per-pair records for the plots) and a Markdown table.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/scoring.h"

namespace r3pm::bench {

struct RunInfo {
  std::string protocol, data, model, model_version, command;
  int pairs = 0, seeds = 0, threads = 1;
  long network_points = 512;  // N of r3pm
  double max_rotation_deg = 45;
  double wall_s = 0;
  int symmetric_pairs = 0;  // pairs scored against more than one valid pose (or an axis)
};

struct MethodReport {
  std::string method;
  MethodSummary summary;
};

// An R3PM method against the best baseline of the same run (docs/BENCHMARKS.md):
// the fastest baseline whose success reaches the method's, or, when none does,
// the most successful one (the faster of equals). ratio = method median /
// baseline median.
struct BaselineComparison {
  std::string method, baseline;
  double method_success = 0, baseline_success = 0;
  double method_ms = 0, baseline_ms = 0, ratio = 0;
  bool baseline_reaches = false;  // the baseline's success >= the method's
};
// One per method named r3pm*, when the run has a baseline (any other method).
std::vector<BaselineComparison> CompareWithBaselines(const std::vector<MethodReport>& methods);

nlohmann::ordered_json ToJson(const RunInfo& info, const std::vector<MethodReport>& methods,
                              const std::vector<PairScore>& scores);
std::string ToMarkdown(const RunInfo& info, const std::vector<MethodReport>& methods);

}  // namespace r3pm::bench
