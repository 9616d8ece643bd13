#pragma once
// Step 4 of docs/ARCHITECTURE.md §2: hypotheses -> verification. The pose
// sources (sources.h) propose starts in a fixed order, cheapest and likeliest
// first; each start is refined by a short GICP run on a few scan points (a
// probe) and scored (verification.h); probing ends when the time budget is
// spent, or earlier when the best pose is aligned with a clear lead; the best
// distinct probes are then refined fully and scored in full, and the verdict
// says whether the winner can be trusted.

#include <chrono>
#include <functional>
#include <optional>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/hypotheses/settings.h"
#include "r3pm/hypotheses/verification.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm {

struct CadModel;

enum class VerdictStatus { kAligned, kAmbiguous, kRejected };
const char* ToString(VerdictStatus status);  // "aligned" | "ambiguous" | "rejected"

struct Verdict {
  VerdictStatus status = VerdictStatus::kRejected;
  double score = 0;   // the winner's verification score
  double margin = 0;  // its lead over the best different placement (its score when there is none)
};

struct SearchInput {
  const Points& scan;               // the fine stage's scan points, normalized scan frame
  const Points& verification_scan;  // the points the score uses, same frame
  const CadModel& cad;
  Eigen::Matrix4f estimate = Eigen::Matrix4f::Identity();  // the coarse stage's
  std::optional<Eigen::Vector3f> sensor{};  // normalized scan frame; none: no visibility term
  double tau = 0;                           // the requested tolerance, normalized units
  const Points* network_source = nullptr;   // for descriptor consensus (may be null)
  const Eigen::MatrixXf* source_context = nullptr;
  uint64_t seed = 0;
  std::optional<std::chrono::steady_clock::time_point> deadline{};  // caps the budget
};

struct Candidate {
  FineResult fine;  // its transform is the pose (normalized scan -> normalized CAD)
  VerificationScore score;
  HypothesisSource source = HypothesisSource::kNetwork;
};

struct SourceRecord {
  HypothesisSource source = HypothesisSource::kNetwork;
  int hypotheses = 0;  // starts probed
  double ms = 0;       // proposing and probing them
};

struct SearchResult {
  Candidate best;
  std::optional<Candidate> runner_up;  // the best placement that differs from the winner's
  Verdict verdict;
  std::vector<SourceRecord> sources;  // in the order they ran
  int hypotheses = 0;                 // starts probed in all
  bool budget_spent = false;  // probing ended by the budget (or deadline), not by the verdict
  double tau = 0;             // the verification's tolerance, normalized units
  ScanNoise noise;            // normalized units
  double probe_ms = 0, refine_ms = 0;
};

enum class SearchPhase { kProbing, kRefining };

// Poses with the same placement of the part: they differ by one of its
// verified self-symmetries, within rotation_deg and `translation`
// (normalized units).
bool SamePlacement(const Eigen::Matrix4f& a, const Eigen::Matrix4f& b, const CadModel& cad,
                   double rotation_deg, double translation);

// `fine`: the fine stage's settings (method none: probes keep their starts).
// `still_wanted` (may be empty) is called before every GICP run and may throw
// to abandon the request. Throws r3pm::Error (kInvalidArgument) on invalid
// settings or fewer points than the fine method needs.
SearchResult SearchHypotheses(const SearchInput& input, const FineSettings& fine,
                              const HypothesisSettings& settings,
                              const std::function<void(SearchPhase)>& still_wanted = {});

}  // namespace r3pm
