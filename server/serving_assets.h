#pragma once
// What a server serves from, loaded once at start-up and then shared read-only
// by every request: the network, the registrar around it, and the CAD library.

#include <filesystem>
#include <memory>
#include <string>

#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"
#include "server/config.h"

namespace r3pm::server {

struct ServingAssets {
  std::shared_ptr<const R3pmNet> net;
  bool default_weights = false;  // no weights file: the seeded untrained network
  std::string model_version;
  std::string weights_checksum;  // empty for built-in weights
  std::unique_ptr<const Registrar> registrar;
  CadLibrary cad_library;
  std::filesystem::path cad_dir;
};

// Loads the model and the CAD library `config` names; logs what it loaded and
// every CAD file it skipped. Throws r3pm::Error naming the file that failed.
std::shared_ptr<const ServingAssets> LoadServingAssets(const ServerConfig& config);

}  // namespace r3pm::server
