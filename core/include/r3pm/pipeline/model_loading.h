#pragma once
// Where the binaries get their network from.

#include <filesystem>
#include <memory>

#include "r3pm/net/r3pm_net.h"

namespace r3pm {

// The model version reported when no trained weights file is available.
inline constexpr const char* kUntrainedModelVersion = "untrained-seed-0";

struct LoadedModel {
  std::shared_ptr<const R3pmNet> net;
  bool is_default_initialisation = false;  // true: no file, seeded initial weights in use
};

// Loads `path`. If `path` does not exist and `allow_fallback` is set (the caller
// passed no explicit model and the shipped one is absent), returns the seeded
// initial network instead: an untrained R3PM-Net still acts as a soft
// nearest-neighbour matcher. Any other problem with the file throws.
LoadedModel LoadModelOrDefault(const std::filesystem::path& path, bool allow_fallback);

}  // namespace r3pm
