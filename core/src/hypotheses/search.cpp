#include "r3pm/hypotheses/search.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/hypotheses/sources.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/pipeline/cad_library.h"

namespace r3pm {
namespace {

using Clock = std::chrono::steady_clock;

// The order sources run in after the estimate. When the estimate explains the
// scan at least in part, around it first: the one-step shifts (a scan on the
// wrong face of a thin wall) and the translation vote (one that slid along the
// part), its end-for-end flips (after which the verdict may end the search),
// the turns, then the sources that do not need the estimate, then local
// starts again around whatever they found. When it explains little (a scan
// turned beyond the network's reach), the global sources first.
//
// The point-pair votes go first of the global sources when the scan has a
// sensor: its normals then face it, one vote settles the sign, and a depth
// frame of a machined part is what the votes read best. Without one they vote
// with both signs, at twice the cost and on half-wrong pairs: after the
// descriptors and the plane faces.
//
// When the estimate already scores as a stop needs, only a rival placement
// can overturn it, and the likeliest rival is its flip: the flips first, so
// that the verdict may end the search after them.
std::vector<HypothesisSource> Schedule(bool plausible, bool confident, bool sensor) {
  using S = HypothesisSource;
  if (plausible) {
    std::vector<S> near{S::kLocalShifts,      S::kTranslationVotes,    S::kSymmetricFlips,
                        S::kLocalTurns,       S::kDescriptorConsensus, S::kPlaneFaces,
                        S::kTranslationVotes, S::kSymmetricFlips,      S::kLocalShifts,
                        S::kFarShifts};
    near.insert(near.begin() + (sensor ? 1 : 4), S::kPairVotes);
    if (confident) near.insert(near.begin(), S::kSymmetricFlips);
    return near;
  }
  if (sensor)
    return {S::kPairVotes,  S::kLocalShifts,      S::kSymmetricFlips, S::kDescriptorConsensus,
            S::kPlaneFaces, S::kTranslationVotes, S::kLocalTurns,     S::kFarShifts};
  return {S::kDescriptorConsensus, S::kPlaneFaces,     S::kPairVotes,  S::kLocalShifts,
          S::kTranslationVotes,    S::kSymmetricFlips, S::kLocalTurns, S::kFarShifts};
}
// The estimate explains the scan "in part" from this share of the accept score
// up (docs/TUNING.md, "Hypotheses").
constexpr double kPlausibleShareOfAccept = 0.35;

// Two placements differ when they are further apart than this (after the
// part's symmetries): a pose this far off is not a refinement of the other.
constexpr double kDistinctDeg = 10.0;
// Probe scores this close count as equal when choosing which of two probes of
// one placement to refine.
constexpr double kSameScore = 0.02;
// A pose equivalent under the part's symmetry explains the scan as well as
// this, or the scan tells the two apart (a fifth of a percent of its points).
constexpr double kEquivalentScore = 0.002;
// An anchored source is asked again only when the best pose moved by more than this.
constexpr double kMovedDeg = 2.0;

// Degrees between two rotations (metrics' RRE).
double DegreesApart(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
  return RotationErrorDeg(a.cast<double>(), b.cast<double>());
}

Eigen::Matrix4f Inverse(const Eigen::Matrix4f& t) {
  return InverseRigid(t.cast<double>()).cast<float>();
}

// Best first; ties keep the order they were found in.
std::vector<size_t> ByScore(const std::vector<Candidate>& candidates) {
  std::vector<size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return candidates[a].score.score > candidates[b].score.score;
  });
  return order;
}

// The highest-scoring candidate that is not the same placement as `winner`.
const Candidate* RunnerUp(const std::vector<Candidate>& candidates,
                          const std::vector<size_t>& order, const Candidate& winner,
                          const CadModel& cad, double distinct_translation) {
  for (const size_t i : order)
    if (!SamePlacement(candidates[i].fine.transform, winner.fine.transform, cad, kDistinctDeg,
                       distinct_translation))
      return &candidates[i];
  return nullptr;
}

Verdict Judge(const Candidate& best, const Candidate* runner_up,
              const HypothesisSettings& settings) {
  Verdict verdict;
  verdict.score = best.score.score;
  // Absolute: within the margin the estimate may have ordered the two (below).
  verdict.margin = std::abs(best.score.score - (runner_up ? runner_up->score.score : 0.0));
  if (verdict.score < settings.accept_score)
    verdict.status = VerdictStatus::kRejected;
  else if (verdict.margin < settings.ambiguity_margin)
    verdict.status = VerdictStatus::kAmbiguous;
  else
    verdict.status = VerdictStatus::kAligned;
  return verdict;
}

// Of the poses the part's verified symmetries make the same placement as
// `pose`, the one nearest `estimate` (the caller's guess, or the network's):
// a symmetric part's answer stays where the caller expects it. The symmetry is
// verified on the CAD alone, within a slack; an equivalent the scan explains
// worse than `pose` (by more than kEquivalentScore) is a different placement
// for this scan, and the pose stays.
Eigen::Matrix4f NearestEquivalent(const Eigen::Matrix4f& pose, double score,
                                  const Eigen::Matrix4f& estimate, const CadModel& cad,
                                  const Verifier& verifier) {
  const Eigen::Matrix4d n = SimilarityMatrix(cad.normalization);
  const Eigen::Matrix4d n_inverse = SimilarityMatrix(cad.normalization.Inverse());
  const auto off_deg = [&](const Eigen::Matrix4f& p) {
    return DegreesApart(p.topLeftCorner<3, 3>(), estimate.topLeftCorner<3, 3>());
  };
  // A turned part's turns about its axis are left alone: its verified
  // symmetry allows a few percent of surface (bolt holes) to differ. Nearest
  // first, so the full score (the costly part) runs on as few as it takes.
  std::vector<std::pair<double, Eigen::Matrix4f>> nearer;
  const double pose_deg = off_deg(pose);
  for (const Eigen::Matrix4d& s : cad.symmetry.transforms) {
    const Eigen::Matrix4f equivalent =
        (InverseRigid(n * s * n_inverse) * pose.cast<double>()).cast<float>();
    if (const double deg = off_deg(equivalent); deg < pose_deg - 1e-6)
      nearer.emplace_back(deg, equivalent);
  }
  std::vector<size_t> order(nearer.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return nearer[a].first < nearer[b].first; });
  for (const size_t i : order)
    if (verifier.Score(nearer[i].second, Verifier::Detail::kFull).score >= score - kEquivalentScore)
      return nearer[i].second;
  return pose;
}

}  // namespace

const char* ToString(VerdictStatus status) {
  switch (status) {
    case VerdictStatus::kAligned:
      return "aligned";
    case VerdictStatus::kAmbiguous:
      return "ambiguous";
    case VerdictStatus::kRejected:
      return "rejected";
  }
  return "?";
}

bool SamePlacement(const Eigen::Matrix4f& a, const Eigen::Matrix4f& b, const CadModel& cad,
                   double rotation_deg, double translation) {
  // d maps the part's placement under a onto that under b (normalized CAD frame).
  const Eigen::Matrix4d d = (b * Inverse(a)).cast<double>();
  const Eigen::Matrix4d n = SimilarityMatrix(cad.normalization);
  const Eigen::Matrix4d n_inverse = SimilarityMatrix(cad.normalization.Inverse());
  const Eigen::Vector3d centroid = cad.fine_centroid.cast<double>();
  const std::vector<Eigen::Matrix4d> identity_only{Eigen::Matrix4d::Identity()};
  const std::vector<Eigen::Matrix4d>& symmetries =
      cad.symmetry.transforms.empty() ? identity_only : cad.symmetry.transforms;
  for (const Eigen::Matrix4d& s : symmetries) {
    // The symmetry in the normalized frame; e is what is left of d after it.
    const Eigen::Matrix4d e = InverseRigid(n * s * n_inverse) * d;
    if ((TransformPoint(e, centroid) - centroid).norm() > translation) continue;
    const Eigen::Matrix3d r = e.topLeftCorner<3, 3>();
    if (cad.symmetry.revolution_axis) {
      const Eigen::Vector3d axis = *cad.symmetry.revolution_axis;
      const double c = std::clamp((r * axis).dot(axis), -1.0, 1.0);
      if (std::acos(c) * 180.0 / std::numbers::pi <= rotation_deg) return true;
    } else if (RotationErrorDeg(r, Eigen::Matrix3d::Identity()) <= rotation_deg) {
      return true;
    }
  }
  return false;
}

SearchResult SearchHypotheses(const SearchInput& input, const FineSettings& fine,
                              const HypothesisSettings& settings,
                              const std::function<void(SearchPhase)>& still_wanted) {
  settings.Validate();
  const Stopwatch watch;
  const Clock::time_point start = Clock::now();
  Clock::time_point probe_until =
      start + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double, std::milli>(settings.budget_ms));
  // Leave at least half the time to the deadline for the final refinement and evaluation.
  const Clock::time_point probe_deadline =
      input.deadline ? start + (*input.deadline - start) / 2 : Clock::time_point::max();
  probe_until = std::min(probe_until, probe_deadline);

  SearchResult result;
  const Verifier verifier(input.verification_scan, input.cad, input.sensor, input.tau,
                          settings.probe_points);
  result.tau = verifier.tau();
  result.noise = verifier.noise();
  const float step = static_cast<float>(fine.max_correspondence_distance);
  const double distinct_translation = step;

  // The fine subset's first columns: a random sample of a shuffled scan, the
  // top rows of a depth frame (the subset keeps the scan's order). Spread
  // evenly over the subset instead, they did no better (docs/TUNING.md).
  const Points probe_scan =
      input.scan.leftCols(std::min<Eigen::Index>(settings.probe_points, input.scan.cols()));
  const std::shared_ptr<const FineSource> probe_source = FineSource::Build(probe_scan, fine);
  FineSettings probe_settings = fine;
  probe_settings.max_iterations = settings.probe_iterations;

  HypothesisContext context{.scan = input.scan, .cad = input.cad};
  context.estimate = input.estimate;
  context.best = input.estimate;
  context.step = step;
  context.network_source = input.network_source;
  context.source_context = input.source_context;
  context.sensor = input.sensor;
  context.seed = input.seed;
  context.fitness = [&](const Eigen::Matrix4f& pose) {
    return verifier.ScanShare(pose, Verifier::Detail::kProbe);
  };

  std::vector<Candidate> probes;
  size_t best = 0;
  std::optional<Eigen::Matrix4f> anchors[kHypothesisSourceCount];
  const auto out_of_time = [&] { return !probes.empty() && Clock::now() >= probe_until; };
  context.out_of_time = out_of_time;
  const bool flips_wanted = (settings.sources & SourceBit(HypothesisSource::kSymmetricFlips)) != 0;
  bool global_seen = false;  // a source other than the network's that ignores the best pose
  // Whether an anchored source already ran from about the current best pose.
  const auto ran_from_best = [&](HypothesisSource kind) {
    const std::optional<Eigen::Matrix4f>& anchor = anchors[static_cast<int>(kind)];
    if (!anchor) return false;
    const Eigen::Matrix4f moved = context.best * Inverse(*anchor);
    return DegreesApart(context.best.topLeftCorner<3, 3>(), anchor->topLeftCorner<3, 3>()) <
               kMovedDeg &&
           moved.topRightCorner<3, 1>().norm() < 0.25f * step;
  };
  const auto settled = [&] {
    const std::vector<size_t> order = ByScore(probes);
    const Candidate& winner = probes[order.front()];
    HypothesisSettings stop = settings;
    stop.accept_score = std::max(settings.accept_score, settings.stop_score);
    const Verdict verdict =
        Judge(winner, RunnerUp(probes, order, winner, input.cad, distinct_translation), stop);
    // Ambiguous for good: once the best scores 1 - margin, no placement found
    // later can lead it by the margin. More probes could still find a better
    // one within it, so this stop waits for a source that looks beyond the
    // best pose's neighbourhood and flips, and needs the two-sided score: with
    // the scan share alone a wrong pose ties with the truth, and the tie says
    // nothing about the part.
    return verdict.status == VerdictStatus::kAligned ||
           (verdict.status == VerdictStatus::kAmbiguous && global_seen &&
            verifier.has_viewpoint() && verdict.score >= 1.0 - settings.ambiguity_margin);
  };
  // Probes what `kind` proposes from the best pose so far; `within_budget`
  // false: every proposal, whatever the time.
  const auto probe_proposals = [&](HypothesisSource kind, const PoseSource& source,
                                   bool within_budget) {
    anchors[static_cast<int>(kind)] = context.best;
    const Stopwatch source_watch;
    SourceRecord record{.source = kind};
    for (const Eigen::Matrix4f& pose : source.Propose(context)) {
      if (within_budget && out_of_time()) {
        result.budget_spent = true;
        break;
      }
      if (still_wanted) still_wanted(SearchPhase::kProbing);
      Candidate probe;
      // The estimate is the likeliest answer, and it may be further off than a
      // short probe converges from: its probe runs every iteration.
      probe.fine = RefineAlignment(*probe_source, *input.cad.fine_target, pose,
                                   kind == HypothesisSource::kNetwork ? fine : probe_settings);
      probe.score = verifier.Score(probe.fine.transform, Verifier::Detail::kProbe);
      probe.source = kind;
      probes.push_back(probe);
      ++record.hypotheses;
      if (probes.back().score.score > probes[best].score.score) best = probes.size() - 1;
    }
    record.ms = source_watch.ElapsedMs();
    result.sources.push_back(record);
    result.hypotheses += record.hypotheses;
    context.best = probes[best].fine.transform;
  };
  std::vector<HypothesisSource> schedule{HypothesisSource::kNetwork};
  for (size_t next = 0; next < schedule.size(); ++next) {
    const HypothesisSource kind = schedule[next];
    const bool wanted =
        kind == HypothesisSource::kNetwork || (settings.sources & SourceBit(kind)) != 0;
    if (!wanted) continue;
    if (out_of_time()) {
      result.budget_spent = true;
      break;
    }
    const std::unique_ptr<PoseSource> source = MakePoseSource(kind);
    if (source->anchored() && ran_from_best(kind)) continue;
    probe_proposals(kind, *source, true);
    if (kind == HypothesisSource::kNetwork && next == 0) {
      const double score = probes.front().score.score;
      const bool plausible = score >= kPlausibleShareOfAccept * settings.accept_score;
      const bool confident = score >= std::max(settings.accept_score, settings.stop_score);
      const std::vector<HypothesisSource> then =
          Schedule(plausible, confident, input.sensor.has_value());
      schedule.insert(schedule.end(), then.begin(), then.end());
    }
    if (result.budget_spent) break;
    global_seen = global_seen || (kind != HypothesisSource::kNetwork && !source->anchored());
    if (!settings.stop_when_aligned || !settled()) continue;
    // The stop needs the best pose's own flips ruled out (or tied): they run
    // next when the best moved since they last did.
    if (!flips_wanted || ran_from_best(HypothesisSource::kSymmetricFlips)) break;
    schedule.insert(schedule.begin() + static_cast<std::ptrdiff_t>(next) + 1,
                    HypothesisSource::kSymmetricFlips);
  }
  // Whatever ended the probing, the answer's likeliest rival on a
  // near-symmetric part is its own flip: when the best moved after the flips
  // last ran (or they never did), they run from it now, past the budget (a
  // handful of probes) though not past the deadline's half, so that no
  // verdict is given without them.
  if (flips_wanted && !ran_from_best(HypothesisSource::kSymmetricFlips) &&
      Clock::now() < probe_deadline)
    probe_proposals(HypothesisSource::kSymmetricFlips,
                    *MakePoseSource(HypothesisSource::kSymmetricFlips), false);
  result.probe_ms = watch.ElapsedMs();

  // The best distinct probes, refined fully on every fine-stage point and
  // scored in full; only those within reach of the best probe's score, since
  // a refinement moves a score by a few hundredths, not more.
  const Stopwatch refine_watch;
  const std::shared_ptr<const FineSource> full_source = FineSource::Build(input.scan, fine);
  const std::vector<size_t> by_probe = ByScore(probes);
  const double within_reach =
      probes[by_probe.front()].score.score - 2 * settings.ambiguity_margin - kSameScore;
  std::vector<Candidate> finalists;
  std::vector<size_t> found_at;  // each finalist's probe index: earlier wins ties
  const auto refine = [&](size_t i) {
    if (still_wanted) still_wanted(SearchPhase::kRefining);
    Candidate finalist;
    finalist.fine =
        RefineAlignment(*full_source, *input.cad.fine_target, probes[i].fine.transform, fine);
    finalist.fine.iterations += probes[i].fine.iterations;
    finalist.score = verifier.Score(finalist.fine.transform, Verifier::Detail::kFull);
    finalist.source = probes[i].source;
    finalists.push_back(finalist);
    found_at.push_back(i);
  };
  refine(by_probe.front());
  // The estimate too when it may tie: a symmetric part's answer then stays
  // where the estimate put it (below).
  if (by_probe.front() != 0 && probes[0].score.score >= within_reach) refine(0);
  int placements = 1;
  for (const size_t i : by_probe) {
    if (placements >= settings.finalists || probes[i].score.score < within_reach) break;
    const bool repeated = std::any_of(finalists.begin(), finalists.end(), [&](const Candidate& f) {
      return SamePlacement(f.fine.transform, probes[i].fine.transform, input.cad, kDistinctDeg,
                           distinct_translation);
    });
    if (!repeated) refine(i), ++placements;
  }
  // Of finalists of one placement at about the same score, the one found
  // first (the estimate before its flips): the answer stays where the caller's
  // guess put it when the part's symmetry cannot tell them apart.
  size_t winner = ByScore(finalists).front();
  for (size_t j = 0; j < finalists.size(); ++j)
    if (found_at[j] < found_at[winner] &&
        finalists[j].score.score >= finalists[winner].score.score - kSameScore &&
        SamePlacement(finalists[j].fine.transform, finalists[winner].fine.transform, input.cad,
                      kDistinctDeg, distinct_translation))
      winner = j;
  std::swap(finalists[winner], finalists.front());
  std::swap(found_at[winner], found_at.front());
  const std::vector<size_t> order = ByScore(finalists);
  result.best = finalists.front();
  // The runner-up among the finalists; else the best different probe, as probed
  // (out of reach of the winner, so its refinement could not change the verdict).
  const Candidate* runner_up =
      RunnerUp(finalists, order, result.best, input.cad, distinct_translation);
  if (!runner_up)
    runner_up = RunnerUp(probes, by_probe, result.best, input.cad, distinct_translation);
  if (runner_up) result.runner_up = *runner_up;
  // Two placements that the score cannot tell apart (within the margin): first
  // the one the scan lies closer on. A partial view of a near-symmetric part
  // lays its points within tau of the part under either, but under the wrong
  // one they sit further from the surface where its features differ.
  if (result.runner_up &&
      result.runner_up->score.score >= result.best.score.score - settings.ambiguity_margin &&
      verifier.TruncatedResidual(result.runner_up->fine.transform) <
          verifier.TruncatedResidual(result.best.fine.transform))
    std::swap(result.best, *result.runner_up);
  result.verdict = Judge(result.best, result.runner_up ? &*result.runner_up : nullptr, settings);
  result.best.fine.transform = NearestEquivalent(
      result.best.fine.transform, result.best.score.score, input.estimate, input.cad, verifier);
  result.refine_ms = refine_watch.ElapsedMs();
  return result;
}

}  // namespace r3pm
