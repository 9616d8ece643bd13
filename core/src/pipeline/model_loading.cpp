#include "r3pm/pipeline/model_loading.h"

namespace r3pm {

LoadedModel LoadModelOrDefault(const std::filesystem::path& path, bool allow_fallback) {
  if (!allow_fallback || std::filesystem::exists(path)) {
    return {R3pmNet::Load(path), false};
  }
  Weights weights = RandomWeights(PaperArchitecture(), 0);
  weights.model_version = kUntrainedModelVersion;
  return {std::make_shared<const R3pmNet>(std::move(weights)), true};
}

}  // namespace r3pm
