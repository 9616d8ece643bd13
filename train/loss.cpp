#include "loss.h"

#include <cmath>

namespace r3pm::train {

LossTerms R3pmLoss(const ForwardOutput& out, const torch::Tensor& source, const torch::Tensor& gt,
                   const LossWeights& weights) {
  LossTerms terms;
  const torch::Tensor gt_moved = ApplyTransform(gt, source);
  const int k = static_cast<int>(out.iterations.size());
  terms.registration = torch::zeros({}, source.options());
  terms.inlier = torch::zeros({}, source.options());
  for (int i = 0; i < k; ++i) {
    const auto& step = out.iterations[static_cast<size_t>(i)];
    const double w = std::pow(weights.discount, k - 1 - i);
    // L_reg = 1/J sum_j ||(R_gt x_j + t_gt) - (R x_j + t)||_1
    const torch::Tensor moved = ApplyTransform(step.transform, source);
    terms.registration = terms.registration + w * (moved - gt_moved).abs().sum(2).mean();
    // RPMNet: penalise mass that goes to the slack row / column.
    terms.inlier = terms.inlier + w * ((1.0 - step.match.sum(2)).mean() + (1.0 - step.match.sum(1)).mean());
  }
  // L_geo_align = 1/J sum_j ||F_xj - sum_k m_jk F_yk||^2 (Eq. l_feat_dist)
  const torch::Tensor& m = out.iterations.back().match;
  const torch::Tensor predicted = torch::matmul(m, out.target_features);
  terms.feature_alignment = (out.source_features - predicted).pow(2).sum(2).mean();
  terms.total = terms.registration + weights.feature_alignment * terms.feature_alignment +
                weights.inlier * terms.inlier;
  return terms;
}

}  // namespace r3pm::train
