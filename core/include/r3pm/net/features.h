#pragma once
// phi, the per-point feature network (paper Sec. 3.1, Eq. mapping).

#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/net/architecture.h"
#include "r3pm/net/layers.h"
#include "r3pm/net/scratch.h"
#include "r3pm/net/weights.h"

namespace r3pm {

struct PhiNet {
  std::vector<LinearLayer> layers;  // 3 -> ... -> D, each followed by ReLU
  GlobalFeatureMode global_feature = GlobalFeatureMode::kNone;
  Eigen::Index feature_dim() const { return layers.empty() ? 0 : layers.back().out(); }
};

// Copies phi's tensors out of `weights` (which must have passed ValidateWeights).
PhiNet PhiNetFromWeights(const Weights& weights);

struct PhiScratch {
  ScratchMatrix ping, pong;
};

// Eq. (mapping) phi: R^3 -> R^D, a shared MLP applied point-wise, so one point's
// descriptor depends on its own coordinates alone (plus, with kAdd, the
// max-pooled descriptor of the whole cloud). Writes D x N into `features`.
void PhiFeatures(const PhiNet& phi, const Points& points, int threads, PhiScratch& scratch,
                 Eigen::Ref<Eigen::MatrixXf> features);
Eigen::MatrixXf PhiFeatures(const PhiNet& phi, const Points& points, int threads = 1);

}  // namespace r3pm
