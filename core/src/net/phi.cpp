#include <algorithm>

#include "parallel_region.h"
#include "r3pm/net/features.h"
#include "tensor_access.h"

namespace r3pm {

PhiNet PhiNetFromWeights(const Weights& weights) {
  PhiNet phi;
  phi.global_feature = weights.architecture.global_feature;
  const auto& widths = weights.architecture.phi_widths;
  for (size_t i = 0; i + 1 < widths.size(); ++i)
    phi.layers.push_back(LinearFromWeights(weights, "phi." + std::to_string(i)));
  return phi;
}

void PhiFeatures(const PhiNet& phi, const Points& points, int threads, PhiScratch& scratch,
                 Eigen::Ref<Eigen::MatrixXf> features) {
  const Eigen::Index n = points.cols();
  const size_t last = phi.layers.size() - 1;
  Eigen::Index pitch = 1;
  double flops = 0.0;
  for (size_t i = 0; i < phi.layers.size(); ++i) {
    if (i < last) pitch = std::max(pitch, phi.layers[i].out());  // the last writes `features`
    flops += 2.0 * static_cast<double>(phi.layers[i].in() * phi.layers[i].out() * n);
  }
  float* ping = scratch.ping.Shape(pitch, n).data();
  float* pong = scratch.pong.Shape(pitch, n).data();
  // Every point is independent, so each worker runs all layers on its own
  // columns: one thread start for the whole network.
  ParallelFor(n, ThreadsFor(flops, threads), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    const Eigen::Index cols = end - begin;
    const float* in = points.data() + 3 * begin;
    Eigen::Index in_rows = 3;
    for (size_t i = 0; i < last; ++i) {
      float* buffer = (i % 2 == 0 ? ping : pong) + pitch * begin;
      Eigen::Map<Eigen::MatrixXf> out(buffer, phi.layers[i].out(), cols);
      ApplyLinear(phi.layers[i], Eigen::Map<const Eigen::MatrixXf>(in, in_rows, cols), out,
                  /*relu=*/true, 1);
      in = buffer;
      in_rows = out.rows();
    }
    ApplyLinear(phi.layers[last], Eigen::Map<const Eigen::MatrixXf>(in, in_rows, cols),
                features.middleCols(begin, cols), /*relu=*/true, 1);
  });
  if (phi.global_feature == GlobalFeatureMode::kAdd && n > 0) {
    const Eigen::VectorXf pooled = features.rowwise().maxCoeff();
    features.colwise() += pooled;
  }
}

Eigen::MatrixXf PhiFeatures(const PhiNet& phi, const Points& points, int threads) {
  PhiScratch scratch;
  Eigen::MatrixXf features(phi.feature_dim(), points.cols());
  PhiFeatures(phi, points, threads, scratch, features);
  return features;
}

}  // namespace r3pm
