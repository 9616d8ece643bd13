#pragma once
// The fine stage with its fitness retry (RegistrationOptions::fine_retry_below_fitness).

#include "r3pm/pipeline/cad_library.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm {

struct FineStageResult {
  FineResult fine;   // the kept run
  int attempts = 1;
  double fitness = 0;  // of the kept run, on `source`
};

// Refines `estimate` (normalized source -> normalized CAD) and, when the result's
// fitness at `tau_cad` (CAD units) is below `retry_below`, probes six shifted starts
// and, when `turn_deg` > 0 and no shifted probe reaches `retry_below`, six starts
// turned by +-turn_deg about the CAD's principal axes, each with a third of the
// iterations; refines the best probe fully and keeps whichever result fits best
// (ties: the first).
FineStageResult RefineWithRetry(const Points& source, const CadModel& cad, const Eigen::Matrix4f& estimate,
                                const FineSettings& settings, double tau_cad, double retry_below,
                                double turn_deg);

}  // namespace r3pm
