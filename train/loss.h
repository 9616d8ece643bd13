#pragma once
// The training loss (paper Sec. 3, Loss Function): L_total = L_reg + L_geo_align,
// plus RPMNet's inlier term that keeps matches from collapsing into the slack,
// and, for the context variant, a descriptor term on the local context.

#include <torch/torch.h>

#include "torch_model.h"

namespace r3pm::train {

struct LossWeights {
  double feature_alignment = 0.01;  // L_geo_align (feature distances are O(10..100))
  double inlier = 0.01;             // RPMNet's wt_inliers
  double discount = 0.5;            // iteration i of K counts discount^(K-1-i)
  // Descriptor term (0: off). The global starts of the fine stage match scan and
  // CAD points by the cosine of their local-context descriptors alone; this term
  // trains those descriptors for that use directly.
  double descriptor = 0;
  double descriptor_sigma = 0.05;       // spread of the soft positives (normalized units)
  double descriptor_temperature = 0.1;  // of the cosine softmax
};

struct LossTerms {
  torch::Tensor total;
  torch::Tensor registration;       // L_reg summed over iterations with the discount
  torch::Tensor feature_alignment;  // L_geo_align of the last iteration
  torch::Tensor inlier;
  torch::Tensor descriptor;  // zero when off or in the paper's variant
};

// `gt` is B x 3 x 4 source -> target.
LossTerms R3pmLoss(const ForwardOutput& out, const torch::Tensor& source,
                   const torch::Tensor& target, const torch::Tensor& gt,
                   const LossWeights& weights);

// Soft-target cross-entropy between descriptor cosines and true positions, both
// ways, B x N x D / B x M x D descriptors of B x N x 3 / B x M x 3 points that
// are already in one frame (the source moved by the true pose). For each point
// the softmax over the other cloud's cosines / temperature is pulled toward a
// Gaussian (sigma) of the true distances; points with no counterpart within
// 2 sigma (cropped away, outliers) are left out.
torch::Tensor DescriptorLoss(const torch::Tensor& source_desc, const torch::Tensor& target_desc,
                             const torch::Tensor& source_aligned, const torch::Tensor& target,
                             double sigma, double temperature);

// Share of points whose most similar descriptor (cosine) on the other cloud lies
// within `radius` of their true position, over both ways; points with no true
// counterpart within `radius` are left out. What the global starts rely on.
double DescriptorHitRate(const torch::Tensor& source_desc, const torch::Tensor& target_desc,
                         const torch::Tensor& source_aligned, const torch::Tensor& target,
                         double radius);

}  // namespace r3pm::train
