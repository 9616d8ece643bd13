#pragma once
// Private to r3pm_net: turns named tensors of a validated Weights into layers.

#include <string>

#include "r3pm/net/layers.h"
#include "r3pm/net/weights.h"

namespace r3pm {

// Throws kInternal naming the tensor when it is missing; callers validate first.
const Tensor& TensorNamed(const Weights& weights, const std::string& name);
LinearLayer LinearFromWeights(const Weights& weights, const std::string& prefix);
GroupNormLayer GroupNormFromWeights(const Weights& weights, const std::string& prefix, int groups);

}  // namespace r3pm
