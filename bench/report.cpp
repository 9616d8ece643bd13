#include "bench/report.h"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <tuple>
#include <utility>
#include <vector>

namespace r3pm::bench {
namespace {

using Json = nlohmann::ordered_json;  // keys in the documented order

Json Optional(const std::optional<double>& v) {
  return v ? Json(*v) : Json(nullptr);
}

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string Fixed(const std::optional<double>& v, int digits) {
  return v ? Fixed(*v, digits) : "n/a";
}

bool IsR3pm(const std::string& method) {
  return method.rfind("r3pm", 0) == 0;
}

}  // namespace

std::vector<BaselineComparison> CompareWithBaselines(const std::vector<MethodReport>& methods) {
  std::vector<BaselineComparison> out;
  for (const auto& [name, m] : methods) {
    if (!IsR3pm(name)) continue;
    // Baselines that reach the method's success first, fastest first; then
    // the rest, most successful first, faster first among equals.
    const auto rank = [&](const MethodReport& b) {
      const bool reaches = b.summary.success_rate >= m.success_rate;
      return std::tuple{!reaches, reaches ? 0.0 : -b.summary.success_rate,
                        b.summary.time_ms_median};
    };
    const MethodReport* best = nullptr;
    for (const MethodReport& b : methods)
      if (!IsR3pm(b.method) && (!best || rank(b) < rank(*best))) best = &b;
    if (!best) continue;
    BaselineComparison c;
    c.method = name;
    c.baseline = best->method;
    c.method_success = m.success_rate;
    c.baseline_success = best->summary.success_rate;
    c.method_ms = m.time_ms_median;
    c.baseline_ms = best->summary.time_ms_median;
    c.ratio = c.baseline_ms > 0 ? c.method_ms / c.baseline_ms : 0;
    c.baseline_reaches = best->summary.success_rate >= m.success_rate;
    out.push_back(c);
  }
  return out;
}

nlohmann::ordered_json ToJson(const RunInfo& info, const std::vector<MethodReport>& methods,
                              const std::vector<PairScore>& scores) {
  Json j = {{"protocol", info.protocol},
            {"pairs", info.pairs},
            {"seeds", info.seeds},
            {"data", info.data},
            {"model", info.model},
            {"model_version", info.model_version},
            {"max_rotation_deg", info.max_rotation_deg},
            {"threads", info.threads},
            {"network_points", info.network_points},
            {"wall_s", info.wall_s},
            {"command", info.command},
            {"symmetric_pairs", info.symmetric_pairs},
            {"std_over", info.seeds >= 2 ? "seeds" : "pairs"}};
  Json& out = j["methods"] = Json::object();
  for (const auto& [name, m] : methods) {
    out[name] = {{"rre_mean", m.rre_mean},
                 {"rre_std", m.rre_std},
                 {"rre_median", m.rre_median},
                 {"rte_mean", m.rte_mean},
                 {"rte_std", m.rte_std},
                 {"chamfer_mean", m.chamfer_mean},
                 {"fitness_loose", m.fitness_loose},
                 {"inlier_rmse_loose", Optional(m.inlier_rmse_loose)},
                 {"fitness_tight", m.fitness_tight},
                 {"inlier_rmse_tight", Optional(m.inlier_rmse_tight)},
                 {"rmse_undefined_pairs_loose", m.rmse_undefined_loose},
                 {"rmse_undefined_pairs_tight", m.rmse_undefined_tight},
                 {"success_rate", m.success_rate},
                 {"symmetric_success_rate", m.symmetric_success_rate},
                 {"generated_pose_success_rate", m.generated_pose_success_rate},
                 {"time_ms_median", m.time_ms_median},
                 {"time_ms_p90", m.time_ms_p90},
                 {"time_ms_p95", m.time_ms_p95},
                 {"verdict_pairs", m.verdict_pairs},
                 {"aligned_correct", m.aligned_correct},
                 {"false_accepts_of_aligned", m.false_accepts},
                 {"ambiguous", m.ambiguous},
                 {"ambiguous_truth_returned", m.ambiguous_truth_returned},
                 {"source_ms_mean", m.source_ms_mean},
                 {"source_hypotheses_mean", m.source_hypotheses_mean},
                 {"rejected", m.rejected},
                 {"wrong_part_pairs", m.wrong_part_pairs},
                 {"wrong_part_rejected", m.wrong_part_rejected},
                 {"stage_ms", m.stage_ms},
                 {"pairs", m.pairs},
                 {"errors", m.errors}};
  }
  Json& comparisons = j["against_best_baseline"] = Json::array();
  for (const BaselineComparison& c : CompareWithBaselines(methods))
    comparisons.push_back({{"method", c.method},
                           {"baseline", c.baseline},
                           {"success_rate", c.method_success},
                           {"baseline_success_rate", c.baseline_success},
                           {"time_ms_median", c.method_ms},
                           {"baseline_time_ms_median", c.baseline_ms},
                           {"ratio_of_medians", c.ratio},
                           {"baseline_reaches_success", c.baseline_reaches}});
  Json& per_pair = j["per_pair"] = Json::array();
  for (const auto& s : scores) {
    per_pair.push_back({{"pair", s.pair},
                        {"method", s.method},
                        {"seed_index", s.seed_index},
                        {"initial_rotation_deg", s.initial_rotation_deg},
                        {"rre", s.rre},
                        {"rte", s.rte},
                        {"chamfer", s.chamfer},
                        {"fitness_tight", s.fitness_tight},
                        {"truth_fitness_tight", s.truth_fitness_tight},
                        {"success", s.success},
                        {"symmetric_success", s.symmetric_success},
                        {"generated_pose_success", s.generated_pose_success},
                        {"time_ms", s.time_ms}});
    if (!s.error.empty()) per_pair.back()["error"] = s.error;
    if (!s.verdict.empty()) {
      per_pair.back()["verdict"] = s.verdict;
      per_pair.back()["verdict_score"] = s.verdict_score;
      per_pair.back()["verdict_margin"] = s.verdict_margin;
      per_pair.back()["winner"] = s.winner;
      per_pair.back()["hypotheses"] = s.hypotheses;
      per_pair.back()["runner_up_success"] = s.runner_up_success;
      per_pair.back()["scan_share"] = s.scan_share;
      per_pair.back()["seen_share"] = s.seen_share;
      per_pair.back()["seen_through"] = s.seen_through;
      per_pair.back()["tolerance_ratio"] = s.tolerance_ratio;
    }
    if (!s.wrong_part_verdict.empty()) {
      per_pair.back()["wrong_part_verdict"] = s.wrong_part_verdict;
      per_pair.back()["wrong_part_score"] = s.wrong_part_score;
    }
  }
  return j;
}

std::string ToMarkdown(const RunInfo& info, const std::vector<MethodReport>& methods) {
  std::ostringstream poses;
  if (info.protocol == "p4")
    poses << "any pose (the simulated depth camera's)";
  else
    poses << "rotations up to " << info.max_rotation_deg << "°";
  std::ostringstream md;
  md << "Protocol **" << info.protocol << "**, " << info.pairs << " pairs (" << info.seeds
     << " seed" << (info.seeds == 1 ? "" : "s") << "), " << poses.str() << ", data `" << info.data
     << "`, model `" << info.model_version << "`, " << info.threads << " thread(s); "
     << info.symmetric_pairs
     << " pair(s) of parts with verified self-symmetries, scored against each valid pose.\n\n";
  md << "| method | RRE ° mean ± std | RRE ° median | RTE mean ± std | Chamfer | fitness / RMSE (τ "
        "0.5) | "
        "fitness / RMSE (tight τ) | success | success, generated pose only | sym. success | time "
        "ms median / p90 | "
        "stages (median ms) |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, m] : methods) {
    std::string stages;
    for (const auto& [stage, ms] : m.stage_ms)
      stages += (stages.empty() ? "" : ", ") + stage + " " + Fixed(ms, 1);
    md << "| " << name << " | " << Fixed(m.rre_mean, 2) << " ± " << Fixed(m.rre_std, 2) << " | "
       << Fixed(m.rre_median, 2) << " | " << Fixed(m.rte_mean, 3) << " ± " << Fixed(m.rte_std, 3)
       << " | " << Fixed(m.chamfer_mean, 4) << " | " << Fixed(m.fitness_loose, 3) << " / "
       << Fixed(m.inlier_rmse_loose, 4) << " | " << Fixed(m.fitness_tight, 3) << " / "
       << Fixed(m.inlier_rmse_tight, 4) << " | " << Fixed(100 * m.success_rate, 1) << " % | "
       << Fixed(100 * m.generated_pose_success_rate, 1) << " % | "
       << Fixed(100 * m.symmetric_success_rate, 1) << " % | " << Fixed(m.time_ms_median, 1) << " / "
       << Fixed(m.time_ms_p90, 1) << " | " << stages << " |\n";
  }
  bool verdicts = false;
  for (const auto& [name, m] : methods) verdicts = verdicts || m.verdict_pairs > 0;
  if (verdicts) {
    md << "\n| method | time ms p95 | aligned and correct | false accepts (of aligned) | ambiguous "
          "| ambiguous, the truth one of the two | rejected | "
          "wrong part rejected |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& [name, m] : methods) {
      if (m.verdict_pairs == 0) continue;
      md << "| " << name << " | " << Fixed(m.time_ms_p95, 1) << " | "
         << Fixed(100 * m.aligned_correct, 1) << " % | " << Fixed(100 * m.false_accepts, 1)
         << " % | " << Fixed(100 * m.ambiguous, 1) << " % | "
         << Fixed(100 * m.ambiguous_truth_returned, 1) << " % | " << Fixed(100 * m.rejected, 1)
         << " % | "
         << (m.wrong_part_pairs > 0 ? Fixed(100 * m.wrong_part_rejected, 1) + " % (" +
                                          std::to_string(m.wrong_part_pairs) + ")"
                                    : std::string("not run"))
         << " |\n";
    }
    for (const auto& [name, m] : methods) {
      if (m.source_ms_mean.empty()) continue;
      std::vector<std::pair<std::string, double>> by_time(m.source_ms_mean.begin(),
                                                          m.source_ms_mean.end());
      std::stable_sort(by_time.begin(), by_time.end(),
                       [](const auto& a, const auto& b) { return a.second > b.second; });
      md << "\n" << name << ", the hypotheses stage by pose source (mean per pair: ms / probes):";
      for (const auto& [source, ms] : by_time)
        md << " " << source << " " << Fixed(ms, 1) << " / "
           << Fixed(m.source_hypotheses_mean.at(source), 1) << ";";
      md << "\n";
    }
  }
  const std::vector<BaselineComparison> comparisons = CompareWithBaselines(methods);
  if (!comparisons.empty()) {
    md << "\n| method | success / median ms | best baseline | its success / median ms | ratio of "
          "medians |\n|---|---|---|---|---|\n";
    for (const BaselineComparison& c : comparisons)
      md << "| " << c.method << " | " << Fixed(100 * c.method_success, 1) << " % / "
         << Fixed(c.method_ms, 1) << " | " << c.baseline
         << (c.baseline_reaches ? "" : " (none reaches this success: the most successful)") << " | "
         << Fixed(100 * c.baseline_success, 1) << " % / " << Fixed(c.baseline_ms, 1) << " | "
         << Fixed(c.ratio, 2) << " |\n";
    md << "\nBest baseline: the fastest method other than R3PM whose success reaches R3PM's, "
          "else the most successful; ratio = R3PM's median time / the baseline's.\n";
  }
  md << "\nSuccess: RRE < 5° and RTE < 0.05 (unit-sphere units) against the closest valid pose: "
        "the generated "
        "one, and those the part's verified self-symmetries make identical (a turned part by its "
        "axis). "
        "Success, generated pose only: against the generated pose alone, as if no part were "
        "symmetric. "
        "Symmetric success: Chamfer under the estimate ≤ 1.1 × Chamfer under the ground truth + "
        "0.005; it is "
        "generous on partial data, where wrong poses can fit better than the true one. RRE alone "
        "misleads on "
        "symmetric shapes: a rotation about a symmetry axis is a correct registration with a large "
        "RRE. "
        "RMSE is the mean over pairs with at least one inlier (n/a: none had one).\n";
  return md.str();
}

}  // namespace r3pm::bench
