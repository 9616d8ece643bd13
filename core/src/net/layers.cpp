#include "r3pm/net/layers.h"

#include <algorithm>
#include <cmath>

#include "r3pm/common/parallel.h"

namespace r3pm {

int ThreadsFor(double flops, int threads) {
  constexpr double kFlopsPerThread = 2e6;  // ~20 us of GEMM: worth one thread start
  return std::clamp(static_cast<int>(flops / kFlopsPerThread), 1, std::max(threads, 1));
}

void ApplyLinear(const LinearLayer& layer, const Eigen::Ref<const Eigen::MatrixXf>& in,
                 Eigen::Ref<Eigen::MatrixXf> out, bool relu, int threads) {
  const Eigen::Index points = in.cols();
  const double flops = 2.0 * static_cast<double>(layer.out() * layer.in() * points);
  ParallelFor(points, ThreadsFor(flops, threads), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    auto block = out.middleCols(begin, end - begin);
    block.noalias() = layer.weight * in.middleCols(begin, end - begin);
    if (relu)
      block.array() = (block.array().colwise() + layer.bias.array()).max(0.0f);
    else
      block.colwise() += layer.bias;
  });
}

void GroupNormMeans(const GroupNormLayer& layer, const Eigen::ArrayXf& channel_sums,
                    double count_per_channel, Eigen::ArrayXf& channel_mean) {
  const Eigen::Index channels = layer.gamma.size(), per_group = channels / layer.groups;
  channel_mean.resize(channels);
  for (Eigen::Index g = 0; g < layer.groups; ++g) {
    const double sum = channel_sums.segment(g * per_group, per_group).cast<double>().sum();
    channel_mean.segment(g * per_group, per_group)
        .setConstant(
            static_cast<float>(sum / (count_per_channel * static_cast<double>(per_group))));
  }
}

void GroupNormScaleShift(const GroupNormLayer& layer, const Eigen::ArrayXf& channel_mean,
                         const Eigen::ArrayXf& centred_square_sums, double count_per_channel,
                         Eigen::ArrayXf& scale, Eigen::ArrayXf& shift) {
  const Eigen::Index channels = layer.gamma.size(), per_group = channels / layer.groups;
  scale.resize(channels);
  for (Eigen::Index g = 0; g < layer.groups; ++g) {
    const double variance =  // biased, as torch
        centred_square_sums.segment(g * per_group, per_group).cast<double>().sum() /
        (count_per_channel * static_cast<double>(per_group));
    const auto inv_std = static_cast<float>(1.0 / std::sqrt(variance + GroupNormLayer::kEpsilon));
    scale.segment(g * per_group, per_group) =
        layer.gamma.segment(g * per_group, per_group).array() * inv_std;
  }
  shift = layer.beta.array() - channel_mean * scale;
}

void ApplyGroupNorm(const GroupNormLayer& layer, Eigen::Ref<Eigen::MatrixXf> x, bool relu,
                    int threads) {
  const Eigen::Index channels = x.rows(), points = x.cols();
  // Two passes (mean, then centred squares) rather than E[x^2] - E[x]^2: the
  // activations after a ReLU have means large against their spread. The
  // reductions run on one thread so the result does not depend on `threads`.
  Eigen::ArrayXf sums = Eigen::ArrayXf::Zero(channels);
  for (Eigen::Index p = 0; p < points; ++p) sums += x.col(p).array();
  Eigen::ArrayXf mean, scale, shift;
  GroupNormMeans(layer, sums, static_cast<double>(points), mean);
  sums.setZero();
  for (Eigen::Index p = 0; p < points; ++p) sums += (x.col(p).array() - mean).square();
  GroupNormScaleShift(layer, mean, sums, static_cast<double>(points), scale, shift);

  const double work = 2.0 * static_cast<double>(channels * points);
  ParallelFor(points, ThreadsFor(work, threads), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    auto block = x.middleCols(begin, end - begin).array();
    if (relu)
      block = ((block.colwise() * scale).colwise() + shift).max(0.0f);
    else
      block = (block.colwise() * scale).colwise() + shift;
  });
}

void ApplyRelu(Eigen::Ref<Eigen::MatrixXf> x) {
  x = x.cwiseMax(0.0f);
}

float Softplus(float x) {
  return x > 20.0f ? x : std::log1p(std::exp(x));
}

}  // namespace r3pm
