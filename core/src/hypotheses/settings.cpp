#include "r3pm/hypotheses/settings.h"

#include <cmath>
#include <sstream>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

constexpr const char* kNames[kHypothesisSourceCount] = {
    "network",           "symmetric-flips", "local-shifts",
    "translation-votes", "local-turns",     "descriptor-consensus",
    "plane-faces",       "far-shifts",      "pair-votes"};

void Require(bool ok, const std::string& what) {
  if (!ok) throw Error(ErrorCode::kInvalidArgument, "invalid hypotheses option: " + what);
}

}  // namespace

const char* ToString(HypothesisSource source) {
  const auto i = static_cast<int>(source);
  return i >= 0 && i < kHypothesisSourceCount ? kNames[i] : "?";
}

HypothesisSource HypothesisSourceFromString(const std::string& text) {
  for (int i = 0; i < kHypothesisSourceCount; ++i)
    if (text == kNames[i]) return static_cast<HypothesisSource>(i);
  std::string known;
  for (int i = 0; i < kHypothesisSourceCount; ++i) known += std::string(i ? ", " : "") + kNames[i];
  throw Error(ErrorCode::kInvalidArgument,
              "unknown hypothesis source '" + text + "' (expected " + known + ")");
}

uint32_t HypothesisSourcesFromList(const std::string& list) {
  if (list == "all") return kAllHypothesisSources;
  uint32_t sources = 0;
  std::stringstream in(list);
  std::string name;
  while (std::getline(in, name, ',')) {
    if (name.empty()) continue;
    sources |= SourceBit(HypothesisSourceFromString(name));
  }
  return sources | SourceBit(HypothesisSource::kNetwork);
}

std::string HypothesisSourcesToList(uint32_t sources) {
  std::string list;
  for (int i = 0; i < kHypothesisSourceCount; ++i)
    if (sources & (1u << i)) list += std::string(list.empty() ? "" : ",") + kNames[i];
  return list;
}

void HypothesisSettings::Validate() const {
  Require(std::isfinite(budget_ms) && budget_ms >= 0 && budget_ms <= 60000,
          "budget_ms must be in [0, 60000], got " + std::to_string(budget_ms));
  Require((sources & ~kAllHypothesisSources) == 0,
          "sources has unknown bits " + std::to_string(sources));
  Require(probe_points >= 32 && probe_points <= 4096,
          "probe_points must be in [32, 4096], got " + std::to_string(probe_points));
  Require(probe_iterations >= 1 && probe_iterations <= 100,
          "probe_iterations must be in [1, 100], got " + std::to_string(probe_iterations));
  Require(finalists >= 1 && finalists <= 8,
          "finalists must be in [1, 8], got " + std::to_string(finalists));
  Require(accept_score >= 0 && accept_score <= 1,
          "accept_score must be in [0, 1], got " + std::to_string(accept_score));
  Require(stop_score >= 0 && stop_score <= 1,
          "stop_score must be in [0, 1], got " + std::to_string(stop_score));
  Require(ambiguity_margin >= 0 && ambiguity_margin <= 1,
          "ambiguity_margin must be in [0, 1], got " + std::to_string(ambiguity_margin));
}

}  // namespace r3pm
