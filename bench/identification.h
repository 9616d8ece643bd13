#pragma once
// The identification protocol of r3pm-bench (docs/BENCHMARKS.md,
// "Identification"): which part is this, against libraries of growing size.
// The library is the bundled parts plus held-out procedural parts (30-200 mm,
// in mm like the bundled ones), nested: the library of 10 is the first 10 of
// the one of 100, and each size identifies against its ids as candidates.
// Queries are depth-camera frames (the P4 simulator's defaults, the parts at
// their true size) of library parts, scored by top-1 accuracy, and of
// procedural parts outside every library, which should come back unknown.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "r3pm/pipeline/identification.h"

namespace r3pm::bench {

struct IdentificationBenchSettings {
  std::filesystem::path bundled_dir;  // the bundled CAD parts (models/cad)
  std::vector<int> library_sizes{10, 30, 100};
  int queries = 50;          // frames of library parts, per library size
  int unknown_queries = 50;  // frames of parts in no library, per library size
  // Procedural seeds: the library's extra parts and the unknown ones, ranges
  // that neither the trainer nor the other protocols draw from.
  uint64_t library_first_seed = 6'000'000;
  uint64_t unknown_first_seed = 7'000'000;
  IdentificationOptions identification;
  int build_threads = 1;  // loading the library
};

struct IdentificationQuery {
  int library_size = 0;
  bool known = true;     // a frame of a library part
  std::string truth;     // the part scanned
  std::string answer;    // "" = unknown
  bool correct = false;  // known: the answer is the truth; unknown: no answer
  int truth_rank = -1;   // known: 0-based place in the shape order; -1 pruned by size
  int registered = 0;    // candidates registered
  std::string best;      // the best registered candidate and its score, the second's
  double best_score = 0, second_score = 0;
  // Known: the verification score of the truth's part registered from the true
  // pose (not timed): below accept_score no registration can confirm the part.
  double truth_score = 0;
  Eigen::Index points = 0;  // the frame's points
  // The first candidates in shape order (the pruning statistic's nearest), with their distances.
  std::vector<std::pair<std::string, double>> nearest;
  double total_ms = 0, prune_ms = 0, register_ms = 0;
};

struct IdentificationSummary {
  int library_size = 0;
  int known = 0, unknown = 0;
  double top1 = 0;               // of the known queries, identified correctly
  double wrong = 0;              // of the known queries, identified as another part
  double truth_shortlisted = 0;  // of the known queries, the truth within the shortlist
  double truth_fits = 0;         // of the known queries, truth_score >= accept_score
  double top1_of_fitting = 0;    // of those, identified correctly
  double unknown_rejected = 0;   // of the unknown queries, answered unknown
  double ms_median = 0, ms_p90 = 0, prune_ms_median = 0, register_ms_median = 0;
  double known_ms_median = 0, unknown_ms_median = 0;
};

struct IdentificationReport {
  std::vector<IdentificationQuery> queries;
  std::vector<IdentificationSummary> sizes;
  double library_build_s = 0;
  int bundled_parts = 0;
};

// Throws r3pm::Error (kInvalidArgument) on sizes below the bundled parts' count
// or bad counts; what the library loading throws.
IdentificationReport RunIdentificationBench(const IdentificationBenchSettings& settings,
                                            const Registrar& registrar, const R3pmNet* net);

std::string ToMarkdown(const IdentificationReport& report, const std::string& command);
nlohmann::ordered_json ToJson(const IdentificationReport& report, const std::string& command);

}  // namespace r3pm::bench
