#pragma once
// Constructors of the pose sources, one file per family; MakePoseSource
// (sources.cpp) picks among them.

#include <memory>

#include "r3pm/hypotheses/sources.h"

namespace r3pm {

inline constexpr double kLocalTurnDeg = 20.0;  // docs/TUNING.md, "Hypotheses"
inline constexpr int kFarShiftSteps = 4;

// Network estimate, flips, shifts and turns (local_starts.cpp); null for other kinds.
std::unique_ptr<PoseSource> MakeLocalSource(HypothesisSource kind);
// Translation votes, descriptor consensus, plane faces (global_starts.cpp); null otherwise.
std::unique_ptr<PoseSource> MakeGlobalSource(HypothesisSource kind);

}  // namespace r3pm
