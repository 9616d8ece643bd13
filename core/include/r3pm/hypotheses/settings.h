#pragma once
// Settings of the hypotheses -> verification stage (docs/ARCHITECTURE.md §2,
// step 4): which pose sources run, the time they may take, and the verdict's
// thresholds. One struct, set per request; the defaults are what the service
// uses when a client sends nothing, and docs/TUNING.md says where they come from.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace r3pm {

// Every way of guessing where the scan lies on the part (hypotheses/sources.h).
enum class HypothesisSource : uint8_t {
  kNetwork,           // the coarse stage's estimate
  kSymmetricFlips,    // the best pose turned end for end (and by quarter turns) about the principal
                      // axes
  kLocalShifts,       // the best pose moved one correspondence distance along each axis
  kTranslationVotes,  // the best rotation at the translations a Hough vote finds
  kLocalTurns,        // the best pose turned a little about each axis
  kDescriptorConsensus,  // RANSAC over the network's pose-invariant local descriptors
  kPlaneFaces,           // rotations laying the scan's plane faces onto the part's
  kFarShifts,            // the best pose moved 2-4 correspondence distances along each axis
  kPairVotes,            // poses that the scan's oriented point pairs vote for on the part
};
inline constexpr int kHypothesisSourceCount = 9;

const char* ToString(HypothesisSource source);
// "network", "symmetric-flips", ... as ToString; throws kInvalidArgument otherwise.
HypothesisSource HypothesisSourceFromString(const std::string& text);
// A comma-separated list of names, or "all"; throws kInvalidArgument naming a bad one.
uint32_t HypothesisSourcesFromList(const std::string& list);
std::string HypothesisSourcesToList(uint32_t sources);

constexpr uint32_t SourceBit(HypothesisSource source) {
  return 1u << static_cast<uint8_t>(source);
}
inline constexpr uint32_t kAllHypothesisSources = (1u << kHypothesisSourceCount) - 1;

struct HypothesisSettings {
  double budget_ms = 50;  // probing time of one request; the request's deadline caps it. [0, 60000]
  uint32_t sources =
      kAllHypothesisSources;  // SourceBit()s of the sources that run (the network's always does)
  Eigen::Index probe_points = 256;  // scan points of a probe's GICP run and score. [32, 4096]
  int probe_iterations = 10;        // GICP iterations of a probe. [1, 100]
  int finalists =
      2;  // most distinct placements refined fully (those within reach of the best). [1, 8]
  double accept_score =
      0.85;  // the verdict is aligned from this score up (with the margin). [0, 1]
  double ambiguity_margin =
      0.05;  // lead over a different placement below which it is ambiguous. [0, 1]
  // Probing ends early once the best pose scores this much, with the margin over
  // any other placement, or once it scores 1 - margin with a rival within the
  // margin (ambiguous whatever comes later); else it runs until the budget is spent. [0, 1]
  double stop_score = 0.95;
  bool stop_when_aligned = true;  // false: probe until the budget is spent whatever the scores
  // Throws r3pm::Error (kInvalidArgument) naming the first field out of range.
  void Validate() const;
};

}  // namespace r3pm
