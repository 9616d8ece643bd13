#include "bench/scoring.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>
#include <utility>

#include "r3pm/common/rigid.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/metrics/metrics.h"

namespace r3pm::bench {
namespace {

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double Std(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

// Nearest-rank percentile.
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / 3.14159265358979323846;
}

// Standard deviation the paper's way: of the per-seed means with 2+ seeds, else over pairs.
double SeedStd(const std::vector<PairScore>& scores, int seeds, double PairScore::*field) {
  std::vector<double> values;
  if (seeds >= 2) {
    std::vector<std::vector<double>> per_seed(static_cast<size_t>(seeds));
    for (const auto& s : scores) per_seed[static_cast<size_t>(s.seed_index)].push_back(s.*field);
    for (const auto& v : per_seed)
      if (!v.empty()) values.push_back(Mean(v));
  } else {
    for (const auto& s : scores) values.push_back(s.*field);
  }
  return Std(values);
}

}  // namespace

TruthFit GroundTruthFit(const BenchPair& pair, const KdTree& target_tree) {
  const Points aligned = TransformPoints(pair.ground_truth.front(), pair.source);
  return {EvaluateAlignment(aligned, pair.target, target_tree, kLooseTau).chamfer,
          EvaluateAlignment(aligned, pair.target, target_tree,
                            kTightTauFraction * BoundingBoxDiagonal(pair.target))
              .fitness};
}

PairScore ScorePair(const BenchPair& pair, const KdTree& target_tree, const TruthFit& truth,
                    const MethodRun& run, Method method) {
  PairScore s;
  s.pair = pair.name;
  s.method = ToString(method);
  s.seed_index = pair.seed_index;
  s.initial_rotation_deg = pair.initial_rotation_deg;
  s.time_ms = run.total_ms;
  s.stages = run.stages;
  s.error = run.error;
  s.verdict = run.verdict;
  s.winner = run.winner;
  s.verdict_score = run.verdict_score;
  s.verdict_margin = run.verdict_margin;
  s.scan_share = run.scan_share;
  s.seen_share = run.seen_share;
  s.seen_through = run.seen_through;
  s.tolerance_ratio = run.tolerance_ratio;
  s.hypotheses = run.hypotheses;
  s.sources = run.sources;

  const Eigen::Vector3d centre = pair.centre ? *pair.centre : Centroid(pair.target).cast<double>();
  const auto pose_error = [&](const Eigen::Matrix4d& gt, const Eigen::Matrix4d& est, bool by_axis) {
    const Eigen::Matrix3d r_gt = gt.topLeftCorner<3, 3>(), r_est = est.topLeftCorner<3, 3>();
    // A turned part is right whenever its axis is: compare the axis seen from the source.
    const double rre = by_axis ? AngleDeg(r_gt.transpose() * *pair.symmetry_axis,
                                          r_est.transpose() * *pair.symmetry_axis)
                               : RotationErrorDeg(r_gt, r_est);
    const double rte =
        pair.centring == Centring::kCadCentroid
            ? (TransformPoint(InverseRigid(gt), centre) - TransformPoint(InverseRigid(est), centre))
                  .norm()
            : TranslationError(gt.topRightCorner<3, 1>(), est.topRightCorner<3, 1>());
    return std::pair{rre, rte};
  };
  // The error against the closest valid pose.
  const auto closest_error = [&](const Eigen::Matrix4d& est) {
    std::pair<double, double> closest{0.0, 0.0};
    bool first = true;
    for (const Eigen::Matrix4d& gt : pair.ground_truth) {
      const auto error = pose_error(gt, est, pair.symmetry_axis.has_value());
      if (first || error.first < closest.first) closest = error;
      first = false;
    }
    return closest;
  };
  const auto correct = [](const std::pair<double, double>& error) {
    return error.first < kSuccessRreDeg && error.second < kSuccessRte;
  };
  const Eigen::Matrix4d& est = run.transform;
  std::tie(s.rre, s.rte) = closest_error(est);
  if (run.runner_up)
    s.runner_up_success = run.error.empty() && correct(closest_error(*run.runner_up));
  s.generated_pose_success =
      run.error.empty() && correct(pose_error(pair.ground_truth.front(), est, false));
  const Points aligned = TransformPoints(est, pair.source);
  const AlignmentQuality loose = EvaluateAlignment(aligned, pair.target, target_tree, kLooseTau);
  const AlignmentQuality tight = EvaluateAlignment(
      aligned, pair.target, target_tree, kTightTauFraction * BoundingBoxDiagonal(pair.target));
  s.chamfer = loose.chamfer;
  s.fitness_loose = loose.fitness;
  s.inlier_rmse_loose = loose.inlier_rmse;
  s.fitness_tight = tight.fitness;
  s.inlier_rmse_tight = tight.inlier_rmse;
  s.success = run.error.empty() && correct({s.rre, s.rte});
  s.symmetric_success = run.error.empty() && s.chamfer <= 1.1 * truth.chamfer + 0.005;
  s.truth_fitness_tight = truth.fitness_tight;
  return s;
}

MethodSummary Summarize(const std::vector<PairScore>& scores, int seeds) {
  MethodSummary m;
  m.pairs = static_cast<int>(scores.size());
  if (scores.empty()) return m;
  std::vector<double> rre, rte, chamfer, fl, ft, rl, rt, time;
  std::map<std::string, std::vector<double>> stages;
  int ok = 0, sym_ok = 0, generated_ok = 0;
  int aligned = 0, aligned_correct = 0, ambiguous = 0, truth_returned = 0, rejected = 0,
      wrong_part_rejected = 0;
  for (const auto& s : scores) {
    if (!s.verdict.empty()) {
      ++m.verdict_pairs;
      aligned += s.verdict == "aligned";
      aligned_correct += s.verdict == "aligned" && s.success;
      ambiguous += s.verdict == "ambiguous";
      truth_returned += s.verdict == "ambiguous" && (s.success || s.runner_up_success);
      for (const SourceSpend& spend : s.sources) {
        m.source_ms_mean[spend.source] += spend.ms;
        m.source_hypotheses_mean[spend.source] += spend.hypotheses;
      }
      rejected += s.verdict == "rejected";
    }
    if (!s.wrong_part_verdict.empty()) {
      ++m.wrong_part_pairs;
      wrong_part_rejected += s.wrong_part_verdict != "aligned";
    }
    rre.push_back(s.rre);
    rte.push_back(s.rte);
    chamfer.push_back(s.chamfer);
    fl.push_back(s.fitness_loose);
    ft.push_back(s.fitness_tight);
    if (s.inlier_rmse_loose)
      rl.push_back(*s.inlier_rmse_loose);
    else
      ++m.rmse_undefined_loose;
    if (s.inlier_rmse_tight)
      rt.push_back(*s.inlier_rmse_tight);
    else
      ++m.rmse_undefined_tight;
    time.push_back(s.time_ms);
    for (const auto& st : s.stages) stages[st.stage].push_back(st.ms);
    ok += s.success;
    sym_ok += s.symmetric_success;
    generated_ok += s.generated_pose_success;
    m.errors += !s.error.empty();
  }
  m.rre_mean = Mean(rre);
  m.rre_median = Percentile(rre, 50);
  m.rte_mean = Mean(rte);
  m.rre_std = SeedStd(scores, seeds, &PairScore::rre);
  m.rte_std = SeedStd(scores, seeds, &PairScore::rte);
  m.chamfer_mean = Mean(chamfer);
  m.fitness_loose = Mean(fl);
  m.fitness_tight = Mean(ft);
  if (!rl.empty()) m.inlier_rmse_loose = Mean(rl);
  if (!rt.empty()) m.inlier_rmse_tight = Mean(rt);
  m.success_rate = static_cast<double>(ok) / static_cast<double>(scores.size());
  m.symmetric_success_rate = static_cast<double>(sym_ok) / static_cast<double>(scores.size());
  m.generated_pose_success_rate =
      static_cast<double>(generated_ok) / static_cast<double>(scores.size());
  m.time_ms_median = Percentile(time, 50);
  m.time_ms_p90 = Percentile(time, 90);
  m.time_ms_p95 = Percentile(time, 95);
  if (m.verdict_pairs > 0) {
    const auto share = [&](double n) { return n / static_cast<double>(m.verdict_pairs); };
    m.aligned_correct = share(aligned_correct);
    m.ambiguous = share(ambiguous);
    m.ambiguous_truth_returned = share(truth_returned);
    for (auto& [source, ms] : m.source_ms_mean) ms = share(ms);
    for (auto& [source, n] : m.source_hypotheses_mean) n = share(n);
    m.rejected = share(rejected);
    m.false_accepts =
        aligned > 0 ? static_cast<double>(aligned - aligned_correct) / static_cast<double>(aligned)
                    : 0;
  }
  if (m.wrong_part_pairs > 0)
    m.wrong_part_rejected =
        static_cast<double>(wrong_part_rejected) / static_cast<double>(m.wrong_part_pairs);
  for (const auto& [stage, v] : stages) m.stage_ms[stage] = Percentile(v, 50);
  return m;
}

}  // namespace r3pm::bench
