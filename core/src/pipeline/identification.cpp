#include "r3pm/pipeline/identification.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <set>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/common/units.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/shape_signature.h"

namespace r3pm {
namespace {

using Clock = std::chrono::steady_clock;

// A scan may be larger than its part's bounding-box diagonal by this factor
// before it is ruled out: noise, flying pixels at the silhouette and the
// depth distortion widen a frame a little beyond the part.
constexpr double kSizeSlack = 1.15;

// Ids echoed in messages are cut to this length (they reach clients in gRPC
// metadata), as CadLibrary::Get does.
std::string Echo(const std::string& id) {
  constexpr size_t kEchoedIdLength = 64;
  if (id.size() <= kEchoedIdLength) return "'" + id + "'";
  return "'" + id.substr(0, kEchoedIdLength) + "...' (" + std::to_string(id.size()) +
         " characters)";
}

void Require(bool ok, const std::string& what) {
  if (!ok) throw Error(ErrorCode::kInvalidArgument, "invalid identification option: " + what);
}

// The models to consider, in the caller's order, each once.
std::vector<const CadModel*> Candidates(const CadLibrary& library,
                                        const std::vector<std::string>& ids) {
  if (library.size() == 0)
    throw Error(ErrorCode::kFailedPrecondition,
                "no CAD models loaded: nothing to identify against");
  std::vector<const CadModel*> out;
  if (ids.empty()) {
    for (const std::string& id : library.ids()) out.push_back(&library.Get(id));
    return out;
  }
  // The list's own faults first: they are the caller's whatever the library holds.
  std::set<std::string> seen;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i].empty())
      throw Error(ErrorCode::kInvalidArgument, "candidate " + std::to_string(i + 1) + " of " +
                                                   std::to_string(ids.size()) +
                                                   " is an empty CAD id");
    if (!seen.insert(ids[i]).second)
      throw Error(ErrorCode::kInvalidArgument, "candidate " + Echo(ids[i]) + " is listed twice");
  }
  for (const std::string& id : ids) out.push_back(&library.Get(id));  // kNotFound naming it
  return out;
}

// A request's cancellation and deadline end the identification; any other
// failure is that candidate's alone.
bool EndsTheRequest(const Error& e) {
  return e.code() == ErrorCode::kCancelled || e.code() == ErrorCode::kDeadlineExceeded;
}

double Score(const CandidateResult& c) {
  return c.registration->verdict.score;
}

// Whether the registered among ranked[0, n) settle the answer: the best is
// clearly aligned (the hypotheses stage's stop_score, as it stops its own
// probing) and leads every other by the ambiguity margin.
bool Settled(const std::vector<CandidateResult>& ranked, size_t n,
             const IdentificationOptions& options) {
  const HypothesisSettings& h = options.registration.hypotheses;
  double best = -1, second = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!ranked[i].registration) continue;
    const double score = ranked[i].registration->verdict.score;
    if (score > best) {
      second = std::max(second, best);
      best = score;
    } else {
      second = std::max(second, score);
    }
  }
  return best >= std::max({options.accept_score, h.accept_score, h.stop_score}) &&
         best - second >= h.ambiguity_margin;
}

// A stable sort through an index: std::stable_sort's temporary buffer is not
// allocated for over-aligned types, and a RegistrationResult holds Eigen
// matrices that AVX builds align to 32 bytes.
template <typename Less>
void Reorder(std::vector<CandidateResult>& v, Less less) {
  std::vector<size_t> order(v.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return less(v[a], v[b]); });
  std::vector<CandidateResult> out;
  out.reserve(v.size());
  for (const size_t i : order) out.push_back(std::move(v[i]));
  v = std::move(out);
}

}  // namespace

const char* ToString(CandidateStage stage) {
  switch (stage) {
    case CandidateStage::kPrunedBySize:
      return "pruned-by-size";
    case CandidateStage::kPrunedByShape:
      return "pruned-by-shape";
    case CandidateStage::kNotReached:
      return "not-reached";
    case CandidateStage::kRegistered:
      return "registered";
    case CandidateStage::kFailed:
      return "failed";
  }
  return "?";
}

void ValidateIdentificationOptions(const IdentificationOptions& options) {
  ValidateOptions(options.registration);
  Require(options.shortlist >= 1 && options.shortlist <= 256,
          "shortlist must be in [1, 256], got " + std::to_string(options.shortlist));
  Require(options.accept_score >= 0 && options.accept_score <= 1,
          "accept_score must be in [0, 1], got " + std::to_string(options.accept_score));
  Require(
      std::isfinite(options.budget_ms) && options.budget_ms >= 0 && options.budget_ms <= 600'000,
      "budget_ms must be in [0, 600000], got " + std::to_string(options.budget_ms));
}

IdentificationResult Identify(const Registrar& registrar, const PointCloud& scan,
                              const CadLibrary& library, const IdentificationOptions& options,
                              NetWorkspace* workspace, const StageHook& hook) {
  const Stopwatch total;
  const Clock::time_point start = Clock::now();
  ValidateIdentificationOptions(options);
  const std::vector<const CadModel*> models = Candidates(library, options.candidates);
  // scan_to_cad_scale converts into the first candidate's unit; a candidate
  // in another unit gets that times the conversion.
  const LengthUnit reference = models.front()->unit;
  const auto scale_of = [&](LengthUnit unit) {
    return options.registration.scan_to_cad_scale * UnitScale(reference, unit);
  };

  PointCloud valid;
  valid.points = scan.points;
  const Eigen::Index dropped = DropNonFinite(valid);
  const Eigen::Index needed = MinimumScanPoints(options.registration);
  if (valid.size() < needed)
    throw Error(ErrorCode::kFailedPrecondition, "scan has " + std::to_string(valid.size()) +
                                                    " valid points (" + std::to_string(dropped) +
                                                    " non-finite dropped of " +
                                                    std::to_string(scan.size()) + "); at least " +
                                                    std::to_string(needed) + " are needed");

  // 1. Pruning, in CAD units: by size, then by shape statistics (computed once
  // per unit the candidates use: one, unless the library mixes them).
  IdentificationResult result;
  const auto in_unit = [&](LengthUnit unit) -> Points {
    return valid.points * static_cast<float>(scale_of(unit));
  };
  const float extent = ScanShape(in_unit(reference), {}, options.registration.seed).extent();
  std::vector<const CadModel*> survivors;
  std::map<LengthUnit, std::vector<int>> rungs;
  for (const CadModel* m : models) {
    if (extent * UnitScale(reference, m->unit) > kSizeSlack * m->bounding_box_diagonal) {
      CandidateResult& c = result.candidates.emplace_back();
      c.cad_id = m->id;
      c.stage = CandidateStage::kPrunedBySize;
      c.shape_distance = std::numeric_limits<double>::infinity();
      continue;
    }
    survivors.push_back(m);
    std::vector<int>& mine = rungs[m->unit];
    mine.insert(mine.end(), m->shape.rungs.begin(), m->shape.rungs.end());
  }
  std::map<LengthUnit, ScanShape> shapes;
  for (const auto& [unit, needed_rungs] : rungs)
    shapes.emplace(unit, ScanShape(in_unit(unit), needed_rungs, options.registration.seed));
  std::vector<CandidateResult> ranked;
  for (const CadModel* m : survivors) {
    CandidateResult& c = ranked.emplace_back();
    c.cad_id = m->id;
    c.shape_distance = shapes.at(m->unit).Distance(m->shape);
  }
  // Ties (e.g. models without statistics, all infinite) keep the candidates' order.
  Reorder(ranked, [](const CandidateResult& a, const CandidateResult& b) {
    return a.shape_distance < b.shape_distance;
  });
  const size_t shortlisted = std::min(ranked.size(), static_cast<size_t>(options.shortlist));
  result.prune_ms = total.ElapsedMs();

  // 2. Registration of the shortlist, likeliest first, in rounds of
  // max(2, threads) candidates, until the budget (or the request's deadline)
  // ends or a round settles the answer; each registration's deadline is that
  // end, so that its hypotheses stage leaves time for its refinement.
  const Stopwatch register_watch;
  Clock::time_point end = start + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double, std::milli>(options.budget_ms));
  if (options.registration.deadline) end = std::min(end, *options.registration.deadline);
  RegistrationOptions per_candidate = options.registration;
  per_candidate.deadline = end;
  const auto threads = static_cast<size_t>(options.registration.threads);
  // Candidates run one per thread: each registration gets one.
  if (threads > 1) per_candidate.threads = 1;
  // At least two per round, so that the likeliest part's nearest look-alike is
  // always registered too and a near-twin comes back ambiguous, not as the one
  // that happened to go first.
  const size_t round = std::max<size_t>(2, threads);
  std::vector<std::optional<Error>> errors(shortlisted);
  const auto register_one = [&](size_t i, NetWorkspace* mine) {
    CandidateResult& c = ranked[i];
    if (Clock::now() >= end) {
      c.stage = CandidateStage::kNotReached;
      return;
    }
    try {
      const CadModel& cad = library.Get(c.cad_id);
      RegistrationOptions own = per_candidate;
      own.scan_to_cad_scale = scale_of(cad.unit);
      c.registration = registrar.Register(valid, cad, own, mine, hook);
      c.stage = CandidateStage::kRegistered;
    } catch (const Error& e) {
      if (EndsTheRequest(e)) throw;
      c.stage = CandidateStage::kFailed;
      c.failure = e.what();
      errors[i] = e;
    } catch (const std::exception& e) {
      c.stage = CandidateStage::kFailed;
      c.failure = e.what();
      errors[i] = Error(ErrorCode::kInternal, e.what());
    }
  };
  NetWorkspace own;
  NetWorkspace* caller_workspace = workspace != nullptr ? workspace : &own;
  size_t begin = 0;
  while (begin < shortlisted) {
    const size_t stop = std::min(shortlisted, begin + round);
    const size_t workers = std::min(threads, stop - begin);
    if (workers <= 1) {
      for (size_t i = begin; i < stop; ++i) register_one(i, caller_workspace);
    } else {
      std::atomic<size_t> next{begin};
      ParallelFor(static_cast<std::ptrdiff_t>(workers), static_cast<int>(workers),
                  [&](std::ptrdiff_t first, std::ptrdiff_t) {
                    NetWorkspace local;
                    NetWorkspace* mine = first == 0 ? caller_workspace : &local;
                    for (size_t i = next++; i < stop; i = next++) register_one(i, mine);
                  });
    }
    begin = stop;
    if (options.registration.hypotheses.stop_when_aligned && Settled(ranked, begin, options)) break;
  }
  for (size_t i = begin; i < shortlisted; ++i) ranked[i].stage = CandidateStage::kNotReached;
  result.register_ms = register_watch.ElapsedMs();

  // 3. The answer. A scan every shortlisted registration refused is the
  // caller's problem (e.g. a degenerate scan): that error, unchanged.
  const auto registered = static_cast<size_t>(
      std::count_if(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(shortlisted),
                    [](const CandidateResult& c) { return c.registration.has_value(); }));
  if (registered == 0)
    for (const auto& e : errors)
      if (e) throw *e;
  // Registered by score, best first; then the rest in shape order.
  Reorder(ranked, [](const CandidateResult& a, const CandidateResult& b) {
    if (a.registration.has_value() != b.registration.has_value()) return a.registration.has_value();
    return a.registration && Score(a) > Score(b);
  });
  if (registered > 0) {
    // The part fits (aligned, or ambiguous between placements of that one
    // part, which does not put its identity in doubt), and no other
    // registered part fits about as well.
    const HypothesisSettings& verdict = options.registration.hypotheses;
    const double best = Score(ranked.front());
    const double second = registered > 1 ? Score(ranked[1]) : 0.0;
    if (best >= std::max(options.accept_score, verdict.accept_score) &&
        best - second >= verdict.ambiguity_margin)
      result.cad_id = ranked.front().cad_id;
  }
  result.candidates.insert(result.candidates.begin(), ranked.begin(), ranked.end());
  result.total_ms = total.ElapsedMs();
  return result;
}

}  // namespace r3pm
