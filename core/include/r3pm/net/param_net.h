#pragma once
// ParamNet (RPMNet's ParameterPredictionNet): predicts the annealing parameter
// beta and the outlier threshold alpha of Eq. (soft_matching) from the current
// alignment state (paper Sec. 3.3).

#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/net/layers.h"
#include "r3pm/net/scratch.h"
#include "r3pm/net/weights.h"

namespace r3pm {

struct ParamNet {
  std::vector<LinearLayer> conv;          // per-point layers 4 -> ... -> 1024
  std::vector<GroupNormLayer> norm;       // one per conv layer, each followed by ReLU
  std::vector<LinearLayer> head;          // 1024 -> 512 -> 256 -> 2 on the pooled vector
  std::vector<GroupNormLayer> head_norm;  // one per hidden head layer, followed by ReLU
};

ParamNet ParamNetFromWeights(const Weights& weights);  // `weights` must be validated

struct MatchParameters {
  float beta = 0.0f;   // annealing: how sharply feature distance decides a match
  float alpha = 0.0f;  // outlier threshold on the squared feature distance
};

struct ParamScratch {
  ScratchMatrix input, ping, pong;
};

// Input: source points padded with a 0 and CAD points padded with a 1,
// concatenated (N + M columns); GroupNorm statistics span both clouds, so the
// CAD half cannot be cached. beta, alpha = softplus(head(maxpool(conv(input)))).
MatchParameters PredictMatchParameters(const ParamNet& net, const Points& source, const Points& cad,
                                       int threads, ParamScratch& scratch);
MatchParameters PredictMatchParameters(const ParamNet& net, const Points& source, const Points& cad,
                                       int threads = 1);

}  // namespace r3pm
