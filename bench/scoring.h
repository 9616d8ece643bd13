#pragma once
// Scores of one registration against its ground truth, and their summary per
// method: the figures and JSON keys of the benchmark issue, computed with the
// shared metric definitions of ARCHITECTURE §5.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_pair.h"
#include "bench/methods.h"

namespace r3pm::bench {

inline constexpr double kLooseTau = 0.5;           // the paper's, unit-sphere units
inline constexpr double kTightTauFraction = 0.01;  // of the target's bounding-box diagonal
inline constexpr double kSuccessRreDeg = 5.0;
inline constexpr double kSuccessRte = 0.05;

struct PairScore {
  std::string pair, method;
  int seed_index = 0;
  double initial_rotation_deg = 0;
  double rre = 0, rte = 0;  // against the closest valid pose
  double chamfer = 0;
  double fitness_loose = 0, fitness_tight = 0;
  std::optional<double> inlier_rmse_loose, inlier_rmse_tight;  // empty: no inliers
  bool success = false;                                        // RRE < 5 deg and RTE < 0.05
  bool symmetric_success = false;  // Chamfer <= 1.1 x Chamfer(ground truth) + 0.005
  // Success against the generated pose alone (the first ground truth, full
  // rotation), as if the part had no symmetry: the figure before valid poses were listed.
  bool generated_pose_success = false;
  // The runner-up (r3pm methods, when one was found) is right: an ambiguous
  // verdict returns both, so the client still holds the truth.
  bool runner_up_success = false;
  double truth_fitness_tight = 0;  // fitness (tight tau) under the ground truth, for comparison
  double time_ms = 0;
  std::vector<StageTime> stages;
  std::string error;
  // r3pm methods (MethodRun): the verdict, and with --wrong-part the verdict of
  // the same scan registered against another part's model.
  std::string verdict, winner, wrong_part_verdict;
  double verdict_score = 0, verdict_margin = 0, wrong_part_score = 0;
  double scan_share = 0, seen_share = 0, seen_through = 0, tolerance_ratio = 0;
  int hypotheses = 0;
  std::vector<SourceSpend> sources;  // r3pm methods: time and probes per pose source
};

// How well the scan fits under its first ground-truth pose, computed once per
// pair: the Chamfer is the reference of the symmetry-robust success; the
// fitness tells a failure the data could have avoided (the estimate fits worse
// than the truth) from an ambiguity (it fits as well or better).
struct TruthFit {
  double chamfer = 0;
  double fitness_tight = 0;
};
TruthFit GroundTruthFit(const BenchPair& pair, const KdTree& target_tree);

PairScore ScorePair(const BenchPair& pair, const KdTree& target_tree, const TruthFit& truth,
                    const MethodRun& run, Method method);

struct MethodSummary {
  int pairs = 0, errors = 0;
  double rre_mean = 0, rre_std = 0, rre_median = 0, rte_mean = 0, rte_std = 0, chamfer_mean = 0;
  double fitness_loose = 0, fitness_tight = 0;
  std::optional<double> inlier_rmse_loose, inlier_rmse_tight;  // over pairs that have inliers
  int rmse_undefined_loose = 0, rmse_undefined_tight = 0;      // pairs without any inlier
  double success_rate = 0, symmetric_success_rate = 0, generated_pose_success_rate = 0;
  double time_ms_median = 0, time_ms_p90 = 0, time_ms_p95 = 0;
  std::map<std::string, double> stage_ms;  // median per stage
  // Verdicts, over pairs that have one (r3pm methods): shares of all pairs,
  // false accepts as a share of the aligned verdicts.
  int verdict_pairs = 0, wrong_part_pairs = 0;
  double aligned_correct = 0, false_accepts = 0, ambiguous = 0, rejected = 0,
         wrong_part_rejected = 0;
  // Ambiguous verdicts whose answer or runner-up is right.
  double ambiguous_truth_returned = 0;
  // Per pose source, means over the pairs with a verdict (a source that did not
  // run counts 0): they add up to the hypotheses stage's mean.
  std::map<std::string, double> source_ms_mean, source_hypotheses_mean;
};

// std is over the per-seed means when there are 2+ seeds (the paper's +-), else over pairs.
MethodSummary Summarize(const std::vector<PairScore>& scores, int seeds);

}  // namespace r3pm::bench
