#pragma once
// R3PM-Net in libtorch, for training. Its parameters are created from
// Architecture::Tensors(), the same list the Eigen runtime and the weights file
// use, so an exported model means the same thing at run time. Batched: clouds
// are B x N x 3.

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "r3pm/net/architecture.h"
#include "r3pm/net/weights.h"

namespace r3pm::train {

struct IterationOutput {
  torch::Tensor transform;    // B x 3 x 4, source -> target
  torch::Tensor match;        // B x N x M, Sinkhorn output without slack
  torch::Tensor beta, alpha;  // B
};

struct ForwardOutput {
  std::vector<IterationOutput> iterations;
  torch::Tensor source_features;  // B x N x D of the last iteration
  torch::Tensor target_features;  // B x M x D
  // The local-context part of the descriptors (B x N / M x D_local), which the
  // pose does not change; undefined in the paper's variant.
  torch::Tensor source_local, target_local;
};

class R3pmNetTorch : public torch::nn::Module {
 public:
  explicit R3pmNetTorch(const Architecture& architecture);

  const Architecture& architecture() const { return architecture_; }

  // The descriptor: phi (Eq. mapping) of B x N x 3 points, then, in the context
  // variant, the local context of each point: B x N x D.
  torch::Tensor Features(const torch::Tensor& points) const;
  // Local context alone (B x N x D_local); undefined tensor in the paper's variant.
  torch::Tensor LocalFeatures(const torch::Tensor& points) const;
  // ParamNet: (beta, alpha), each B.
  std::pair<torch::Tensor, torch::Tensor> MatchParameters(const torch::Tensor& source,
                                                          const torch::Tensor& target) const;
  // K iterations from the identity. Gradients do not flow through the pose
  // used to transform the source between iterations (as RPMNet).
  ForwardOutput Forward(const torch::Tensor& source, const torch::Tensor& target,
                        int iterations) const;

  // Export to / import from the runtime's weights structure (names from Tensors()).
  Weights ToWeights() const;
  void LoadWeights(const Weights& weights);

  const torch::Tensor& param(const std::string& name) const { return params_.at(name); }

 private:
  torch::Tensor LinearLayer(const torch::Tensor& x, const std::string& prefix) const;
  torch::Tensor PhiFeatures(const torch::Tensor& points) const;
  // phi's part followed by the local context when the variant has one.
  static torch::Tensor WithLocal(const torch::Tensor& phi, const torch::Tensor& local);
  Architecture architecture_;
  std::map<std::string, torch::Tensor> params_;
};

// The runtime's pair features (net/local_context.h) of every cloud of a B x N x 3
// batch: B x N x k x kLocalPairInputs. Inputs, not learned: computed by the same
// code the service runs, so training and inference see identical values.
torch::Tensor LocalPairInputs(const torch::Tensor& points, int neighbors, double radius);

// Log-domain Sinkhorn with slack row and column (RPMNet); returns log M without slack.
torch::Tensor SinkhornLogDomain(const torch::Tensor& log_affinity, int iterations);
// Weighted Kabsch with the reflection fix: B x N x 3 pairs + B x N weights -> B x 3 x 4.
torch::Tensor WeightedKabsch(const torch::Tensor& source, const torch::Tensor& target,
                             const torch::Tensor& weights);
// Applies B x 3 x 4 transforms to B x N x 3 points.
torch::Tensor ApplyTransform(const torch::Tensor& transform, const torch::Tensor& points);

}  // namespace r3pm::train
