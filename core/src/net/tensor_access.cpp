#include "tensor_access.h"

#include "r3pm/common/error.h"

namespace r3pm {

const Tensor& TensorNamed(const Weights& weights, const std::string& name) {
  const auto it = weights.tensors.find(name);
  if (it == weights.tensors.end())
    throw Error(ErrorCode::kInternal, "network weights lack tensor '" + name + "'");
  return it->second;
}

LinearLayer LinearFromWeights(const Weights& weights, const std::string& prefix) {
  const Tensor& w = TensorNamed(weights, prefix + ".weight");
  const Tensor& b = TensorNamed(weights, prefix + ".bias");
  LinearLayer layer;
  // Row-major [out, in] on disk, column-major in Eigen.
  layer.weight =
      Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          w.values.data(), w.shape.at(0), w.shape.at(1));
  layer.bias = Eigen::Map<const Eigen::VectorXf>(b.values.data(), b.shape.at(0));
  return layer;
}

GroupNormLayer GroupNormFromWeights(const Weights& weights, const std::string& prefix, int groups) {
  const Tensor& gamma = TensorNamed(weights, prefix + ".weight");
  const Tensor& beta = TensorNamed(weights, prefix + ".bias");
  GroupNormLayer layer;
  layer.groups = groups;
  layer.gamma = Eigen::Map<const Eigen::VectorXf>(gamma.values.data(), gamma.shape.at(0));
  layer.beta = Eigen::Map<const Eigen::VectorXf>(beta.values.data(), beta.shape.at(0));
  return layer;
}

}  // namespace r3pm
