#include <algorithm>
#include <cmath>

#include "r3pm/common/random.h"
#include "r3pm/net/weights.h"

namespace r3pm {

// One Rng stream drawn in Tensors() order, so a seed gives the same network on
// every platform. Linear weights He-uniform U(+-sqrt(6 / fan_in)), biases 0,
// GroupNorm the identity (gamma 1, beta 0): the untrained phi is then a smooth,
// norm-preserving map of xyz and the whole net a soft nearest-neighbour matcher.
Weights RandomWeights(const Architecture& architecture, uint64_t seed) {
  ValidateArchitecture(architecture);
  Weights weights;
  weights.architecture = architecture;
  weights.model_version = "random-seed-" + std::to_string(seed);
  Rng rng(seed);
  for (const TensorSpec& spec : architecture.Tensors()) {
    Tensor t;
    t.shape = spec.shape;
    t.values.resize(static_cast<size_t>(spec.numel()));
    const bool norm = spec.name.find("norm.") != std::string::npos;
    const bool bias = spec.name.ends_with(".bias");
    if (norm) {
      std::fill(t.values.begin(), t.values.end(), bias ? 0.0f : 1.0f);  // GroupNorm identity
    } else if (bias) {
      std::fill(t.values.begin(), t.values.end(), 0.0f);
    } else {
      // He-uniform: keeps the activations' second moment through ReLU layers.
      const double bound = std::sqrt(6.0 / static_cast<double>(spec.shape[1]));
      for (float& v : t.values) v = static_cast<float>(rng.Uniform(-bound, bound));
    }
    weights.tensors.emplace(spec.name, std::move(t));
  }
  return weights;
}

}  // namespace r3pm
