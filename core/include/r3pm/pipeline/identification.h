#pragma once
// Which part is this (docs/ARCHITECTURE.md §2, identification): one scan
// against a list of CAD models. Cheap pruning first — a candidate smaller than
// the scan cannot be it, and a shape-statistics distance (geometry/
// shape_signature.h) orders the rest — then full registrations of the
// likeliest candidates within the budget, ranked by their verification score.
// The answer is the best registered candidate when its score reaches
// accept_score (its verdict aligned, or ambiguous between two placements of
// that part: its identity is not in doubt) and leads every other registered
// candidate's by the ambiguity_margin; else none ("unknown": no candidate
// fits, or two fit about as well). Registration goes in rounds of max(2,
// threads) candidates and ends early once a round settles the answer (the best
// scores the hypotheses' stop_score with that lead; not when their
// stop_when_aligned is off). Two per round at least: the likeliest part's
// nearest look-alike is always registered too, so that a near twin comes
// back unknown (two fit) rather than as whichever went first.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm {

struct IdentificationOptions {
  // CAD ids to consider; empty: the whole library. Unknown or empty ids and
  // duplicates are errors (kInvalidArgument / kNotFound, naming them).
  std::vector<std::string> candidates;
  // Options of every candidate's registration (unit, tolerance, hypotheses,
  // seed, threads, deadline); the verdict's ambiguity_margin is also the
  // answer's least lead. scan_to_cad_scale converts the scan into the first
  // candidate's unit (the library's first id without candidates); a candidate
  // in another unit gets that times the conversion between the two. The
  // deadline bounds the whole identification. With threads > 1 that many
  // candidates register at once, one thread each.
  RegistrationOptions registration;
  // The answer's least verification score (and at least the verdict's
  // accept_score). Stricter than one registration's 0.85: every wrong part
  // registered is another chance of a wrong fit. On depth-camera frames 0.9
  // turned away about half the unknown parts that 0.85 accepted, for at most
  // 3 points of top-1 (docs/BENCHMARKS.md, "Identification"). [0, 1]
  double accept_score = 0.9;
  // Candidates registered in full, at most: the best `shortlist` after pruning. [1, 256]
  int shortlist = 4;
  // The whole identification's time (capped by the deadline): a shortlisted
  // candidate whose registration would start after it is not reached, and each
  // registration's hypotheses stage is capped by it; a registration under way
  // finishes (its coarse and refinement stages are not cut). [0, 600000]
  double budget_ms = 400;
};

// Throws kInvalidArgument naming the first option out of range.
void ValidateIdentificationOptions(const IdentificationOptions& options);

enum class CandidateStage {
  kPrunedBySize,   // the scan is larger than the part could be
  kPrunedByShape,  // its shape statistics ranked it out of the shortlist
  kNotReached,     // shortlisted, not registered: the budget ended, or a round settled it
  kRegistered,     // registered; `registration` holds the result
  kFailed          // its registration failed (message in `failure`)
};
const char* ToString(CandidateStage stage);

struct CandidateResult {
  std::string cad_id;
  CandidateStage stage = CandidateStage::kPrunedByShape;
  // The pruning statistic: smaller is likelier; infinite when pruned by size
  // or when nothing of the scan was comparable.
  double shape_distance = 0;
  std::optional<RegistrationResult> registration;
  std::string failure;
};

struct IdentificationResult {
  std::optional<std::string> cad_id;        // the part identified; none: unknown
  std::vector<CandidateResult> candidates;  // registered first, by score; then the rest
  double prune_ms = 0, register_ms = 0, total_ms = 0;
};

// Errors: options out of range, empty or repeated candidate ids
// (kInvalidArgument), an unknown id (kNotFound), an empty library or too few
// valid scan points (kFailedPrecondition); when every shortlisted
// registration fails, the first one's error (e.g. the door check's
// kInvalidArgument); kCancelled or kDeadlineExceeded from `hook`. A single
// candidate's other failure is recorded in its `failure`. `workspace` serves
// the calling thread; `hook` is called from every registering thread (it must
// be thread-safe when threads > 1).
IdentificationResult Identify(const Registrar& registrar, const PointCloud& scan,
                              const CadLibrary& library, const IdentificationOptions& options,
                              NetWorkspace* workspace = nullptr, const StageHook& hook = {});

}  // namespace r3pm
