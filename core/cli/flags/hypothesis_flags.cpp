#include "hypothesis_flags.h"

namespace r3pm::cli {

void HypothesisFlags::Add(CLI::App& app) {
  app.add_option("--budget-ms", settings_.budget_ms,
                 "Time for probing pose hypotheses, ms (the deadline caps it)")
      ->check(CLI::Range(0.0, 60000.0))
      ->capture_default_str();
  std::string names;
  for (int i = 0; i < kHypothesisSourceCount; ++i)
    names += std::string(i ? ", " : "") + ToString(static_cast<HypothesisSource>(i));
  app.add_option("--hypotheses", sources_, "Pose sources, comma-separated, or all (" + names + ")")
      ->capture_default_str();
  app.add_option("--accept-score", settings_.accept_score,
                 "Verification score from which a pose is aligned")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--ambiguity-margin", settings_.ambiguity_margin,
                 "Lead over a different placement below which the verdict is ambiguous")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--probe-points", settings_.probe_points, "Scan points of each hypothesis probe")
      ->check(CLI::Range(32, 4096))
      ->capture_default_str();
  app.add_option("--probe-iterations", settings_.probe_iterations,
                 "GICP iterations of each hypothesis probe")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--finalists", settings_.finalists, "Best distinct probes refined fully")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  app.add_flag("--no-early-stop", no_early_stop_,
               "Probe until the budget is spent, even once a pose is aligned");
}

HypothesisSettings HypothesisFlags::Resolve() const {
  HypothesisSettings settings = settings_;
  settings.sources = HypothesisSourcesFromList(sources_);
  settings.stop_when_aligned = !no_early_stop_;
  settings.Validate();
  return settings;
}

}  // namespace r3pm::cli
