#include "r3pm/net/param_net.h"

#include <algorithm>

#include "parallel_region.h"
#include "tensor_access.h"

namespace r3pm {

ParamNet ParamNetFromWeights(const Weights& weights) {
  const Architecture& arch = weights.architecture;
  ParamNet net;
  for (size_t i = 0; i + 1 < arch.param_widths.size(); ++i) {
    const std::string index = std::to_string(i);
    net.conv.push_back(LinearFromWeights(weights, "param.conv." + index));
    net.norm.push_back(GroupNormFromWeights(weights, "param.norm." + index, arch.param_groups[i]));
  }
  for (size_t i = 0; i + 1 < arch.param_head.size(); ++i) {
    const std::string index = std::to_string(i);
    net.head.push_back(LinearFromWeights(weights, "param.head." + index));
    if (i + 2 < arch.param_head.size())
      net.head_norm.push_back(
          GroupNormFromWeights(weights, "param.head_norm." + index, arch.param_head_groups[i]));
  }
  return net;
}

namespace {

// Per-point layers: Linear, GroupNorm over all N + M points, ReLU, then the
// max-pool. Each worker owns a block of points for the whole stack; GroupNorm's
// statistics are the only exchange, summed over workers in a fixed order.
Eigen::VectorXf PooledPointFeatures(const ParamNet& net, Eigen::Index total, int threads,
                                    ParamScratch& scratch) {
  Eigen::Index pitch = 1;
  double flops = 0.0;
  for (const LinearLayer& layer : net.conv) {
    pitch = std::max(pitch, layer.out());
    flops += 2.0 * static_cast<double>(layer.in() * layer.out() * total);
  }
  const float* input = scratch.input.Shape(4, total).data();
  float* ping = scratch.ping.Shape(pitch, total).data();
  float* pong = scratch.pong.Shape(pitch, total).data();
  const int workers = static_cast<int>(std::min<Eigen::Index>(ThreadsFor(flops, threads), total));
  std::vector<Eigen::ArrayXf> sums(workers, Eigen::ArrayXf(pitch));
  std::vector<Eigen::ArrayXf> squares(workers, Eigen::ArrayXf(pitch));
  const Eigen::Index width = net.conv.back().out();
  std::vector<Eigen::VectorXf> pooled(workers, Eigen::VectorXf(width));
  const auto count = static_cast<double>(total);

  ParallelRegion(workers, [&](int worker, WorkerBarrier& sync) {
    const auto [begin, end] = WorkerShare(total, worker, workers);
    const Eigen::Index cols = end - begin;
    Eigen::ArrayXf reduced(pitch), mean, scale, shift;
    auto reduce = [&](const std::vector<Eigen::ArrayXf>& parts, Eigen::Index channels) {
      reduced.head(channels) = parts[0].head(channels);
      for (int w = 1; w < workers; ++w) reduced.head(channels) += parts[w].head(channels);
      return reduced.head(channels);
    };
    const float* in = input + 4 * begin;
    Eigen::Index in_rows = 4;
    for (size_t i = 0; i < net.conv.size(); ++i) {
      const Eigen::Index channels = net.conv[i].out();
      float* buffer = (i % 2 == 0 ? ping : pong) + pitch * begin;
      Eigen::Map<Eigen::MatrixXf> out(buffer, channels, cols);
      ApplyLinear(net.conv[i], Eigen::Map<const Eigen::MatrixXf>(in, in_rows, cols), out, false, 1);

      auto& my_sums = sums[static_cast<size_t>(worker)];
      my_sums.head(channels).setZero();
      for (Eigen::Index p = 0; p < cols; ++p) my_sums.head(channels) += out.col(p).array();
      sync.arrive_and_wait();
      GroupNormMeans(net.norm[i], reduce(sums, channels), count, mean);
      // Two passes (mean, then centred squares): post-ReLU activations have
      // means large against their spread, where E[x^2] - E[x]^2 cancels.
      auto& my_squares = squares[static_cast<size_t>(worker)];
      my_squares.head(channels).setZero();
      for (Eigen::Index p = 0; p < cols; ++p)
        my_squares.head(channels) += (out.col(p).array() - mean).square();
      sync.arrive_and_wait();
      GroupNormScaleShift(net.norm[i], mean, reduce(squares, channels), count, scale, shift);
      for (Eigen::Index p = 0; p < cols; ++p)
        out.col(p).array() = (out.col(p).array() * scale + shift).max(0.0f);
      in = buffer;
      in_rows = channels;
    }
    pooled[static_cast<size_t>(worker)] =
        Eigen::Map<const Eigen::MatrixXf>(in, width, cols).rowwise().maxCoeff();
  });
  Eigen::VectorXf result = pooled[0];
  for (int w = 1; w < workers; ++w) result = result.cwiseMax(pooled[static_cast<size_t>(w)]);
  return result;
}

}  // namespace

MatchParameters PredictMatchParameters(const ParamNet& net, const Points& source, const Points& cad,
                                       int threads, ParamScratch& scratch) {
  const Eigen::Index n = source.cols(), m = cad.cols();
  auto input = scratch.input.Shape(4, n + m);
  input.topLeftCorner(3, n) = source;
  input.block(3, 0, 1, n).setZero();
  input.topRightCorner(3, m) = cad;
  input.bottomRightCorner(1, m).setOnes();

  // Max-pooled over all N + M points: the global state of the pair.
  Eigen::VectorXf x = PooledPointFeatures(net, n + m, threads, scratch);
  for (size_t i = 0; i < net.head.size(); ++i) {
    Eigen::VectorXf y = net.head[i].weight * x + net.head[i].bias;
    if (i < net.head_norm.size()) ApplyGroupNorm(net.head_norm[i], y, /*relu=*/true, 1);
    x.swap(y);
  }
  return {Softplus(x(0)), Softplus(x(1))};
}

MatchParameters PredictMatchParameters(const ParamNet& net, const Points& source, const Points& cad,
                                       int threads) {
  ParamScratch scratch;
  return PredictMatchParameters(net, source, cad, threads, scratch);
}

}  // namespace r3pm
