#pragma once
// The hypotheses stage's settings as command-line flags, one definition for
// every tool that registers (r3pm register, r3pm-bench).

#include <CLI/CLI.hpp>
#include <string>

#include "r3pm/hypotheses/settings.h"

namespace r3pm::cli {

class HypothesisFlags {
 public:
  // Adds --budget-ms, --hypotheses, --accept-score, --ambiguity-margin,
  // --probe-points, --probe-iterations, --finalists, --no-early-stop.
  void Add(CLI::App& app);
  // The settings the flags give; throws r3pm::Error (kInvalidArgument) on a bad source name.
  HypothesisSettings Resolve() const;

 private:
  HypothesisSettings settings_;
  std::string sources_ = "all";
  bool no_early_stop_ = false;
};

}  // namespace r3pm::cli
