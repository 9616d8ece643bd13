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

nlohmann::ordered_json ToJson(const RunInfo& info, const std::vector<MethodReport>& methods,
                              const std::vector<PairScore>& scores);
std::string ToMarkdown(const RunInfo& info, const std::vector<MethodReport>& methods);

}  // namespace r3pm::bench
