#pragma once
// Private to r3pm_net: the per-worker scratch behind NetWorkspace.

#include "r3pm/net/features.h"
#include "r3pm/net/matching.h"
#include "r3pm/net/param_net.h"
#include "r3pm/net/r3pm_net.h"
#include "r3pm/net/scratch.h"

namespace r3pm {

struct NetWorkspace::Buffers {
  PhiScratch phi;
  ParamScratch param;
  ScratchMatrix source_features;  // D x N
  ScratchMatrix assignment;       // N x M: log affinity, then M in place
  ScratchMatrix context_product;  // N x M: the local context's share of F_x^T F_y
  Correspondences correspondences;
  Points moved_source;
};

}  // namespace r3pm
