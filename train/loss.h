#pragma once
// The training loss (paper Sec. 3, Loss Function): L_total = L_reg + L_geo_align,
// plus RPMNet's inlier term that keeps matches from collapsing into the slack.

#include <torch/torch.h>

#include "torch_model.h"

namespace r3pm::train {

struct LossWeights {
  double feature_alignment = 0.01;  // L_geo_align (feature distances are O(10..100))
  double inlier = 0.01;             // RPMNet's wt_inliers
  double discount = 0.5;            // iteration i of K counts discount^(K-1-i)
};

struct LossTerms {
  torch::Tensor total;
  torch::Tensor registration;       // L_reg summed over iterations with the discount
  torch::Tensor feature_alignment;  // L_geo_align of the last iteration
  torch::Tensor inlier;
};

// `gt` is B x 3 x 4 source -> target.
LossTerms R3pmLoss(const ForwardOutput& out, const torch::Tensor& source, const torch::Tensor& gt,
                   const LossWeights& weights);

}  // namespace r3pm::train
