#include "loss.h"

#include <cmath>

namespace r3pm::train {
namespace {

// B x N x M cosine similarity of two descriptor sets.
torch::Tensor Cosine(const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor an = a / (a.norm(2, 2, true) + 1e-8);
  const torch::Tensor bn = b / (b.norm(2, 2, true) + 1e-8);
  return torch::matmul(an, bn.transpose(1, 2));
}

// One direction of DescriptorLoss: rows of `cosine` / `dist` are the queries.
torch::Tensor SoftTargetCrossEntropy(const torch::Tensor& cosine, const torch::Tensor& dist,
                                     double sigma, double temperature) {
  const torch::Tensor log_p = torch::log_softmax(cosine / temperature, 2);
  const torch::Tensor q = torch::softmax(-dist.pow(2) / (2 * sigma * sigma), 2);
  const torch::Tensor has_match =
      (std::get<0>(dist.min(2)) < 2 * sigma).to(cosine.dtype());  // B x N
  const torch::Tensor per_point = -(q * log_p).sum(2);
  return (per_point * has_match).sum() / has_match.sum().clamp_min(1);
}

}  // namespace

torch::Tensor DescriptorLoss(const torch::Tensor& source_desc, const torch::Tensor& target_desc,
                             const torch::Tensor& source_aligned, const torch::Tensor& target,
                             double sigma, double temperature) {
  const torch::Tensor dist = torch::cdist(source_aligned.detach(), target.detach());  // B x N x M
  const torch::Tensor cosine = Cosine(source_desc, target_desc);
  return 0.5 *
         (SoftTargetCrossEntropy(cosine, dist, sigma, temperature) +
          SoftTargetCrossEntropy(cosine.transpose(1, 2), dist.transpose(1, 2), sigma, temperature));
}

double DescriptorHitRate(const torch::Tensor& source_desc, const torch::Tensor& target_desc,
                         const torch::Tensor& source_aligned, const torch::Tensor& target,
                         double radius) {
  torch::NoGradGuard no_grad;
  const torch::Tensor dist = torch::cdist(source_aligned, target);
  const torch::Tensor cosine = Cosine(source_desc, target_desc);
  double hits = 0, counted = 0;
  for (const auto& [c, d] :
       {std::pair{cosine, dist}, std::pair{cosine.transpose(1, 2), dist.transpose(1, 2)}}) {
    const torch::Tensor best = std::get<1>(c.max(2, true));  // B x N x 1
    const torch::Tensor at_best =
        d.gather(2, best).squeeze(2);  // true distance to the chosen point
    const torch::Tensor counts = std::get<0>(d.min(2)) < radius;  // has a true counterpart
    hits += (counts & (at_best < radius)).sum().item<double>();
    counted += counts.sum().item<double>();
  }
  return counted > 0 ? hits / counted : 0;
}

LossTerms R3pmLoss(const ForwardOutput& out, const torch::Tensor& source,
                   const torch::Tensor& target, const torch::Tensor& gt,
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
    terms.inlier =
        terms.inlier + w * ((1.0 - step.match.sum(2)).mean() + (1.0 - step.match.sum(1)).mean());
  }
  // L_geo_align = 1/J sum_j ||F_xj - sum_k m_jk F_yk||^2 (Eq. l_feat_dist)
  const torch::Tensor& m = out.iterations.back().match;
  const torch::Tensor predicted = torch::matmul(m, out.target_features);
  terms.feature_alignment = (out.source_features - predicted).pow(2).sum(2).mean();
  terms.descriptor = torch::zeros({}, source.options());
  if (weights.descriptor > 0 && out.source_local.defined())
    terms.descriptor = DescriptorLoss(out.source_local, out.target_local, gt_moved, target,
                                      weights.descriptor_sigma, weights.descriptor_temperature);
  terms.total = terms.registration + weights.feature_alignment * terms.feature_alignment +
                weights.inlier * terms.inlier + weights.descriptor * terms.descriptor;
  return terms;
}

}  // namespace r3pm::train
