#pragma once
// Generalized-ICP (Segal et al. 2009) on PCL's cost and covariances, minimised by
// one Gauss-Newton step per correspondence set instead of PCL's BFGS passes: the
// hypotheses stage's probes run it many times per request. Called by
// RefineAlignment after it has checked the arguments.

#include "r3pm/refine/fine_registration.h"

namespace r3pm {

FineResult GaussNewtonGicp(const FineSource& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings);

}  // namespace r3pm
