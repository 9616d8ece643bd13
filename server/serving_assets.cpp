#include "server/serving_assets.h"

#include <spdlog/spdlog.h>

#include "r3pm/common/stopwatch.h"
#include "r3pm/pipeline/model_loading.h"

namespace r3pm::server {

std::shared_ptr<const ServingAssets> LoadServingAssets(const ServerConfig& config) {
  auto assets = std::make_shared<ServingAssets>();
  Stopwatch watch;
  // A fallback only when the operator named no model: a typo in --model must fail loudly.
  LoadedModel model = LoadModelOrDefault(config.model, !config.model_given);
  assets->net = model.net;
  assets->default_weights = model.is_default_initialisation;
  assets->model_version = assets->net->weights().model_version;
  assets->weights_checksum = model.is_default_initialisation ? "" : assets->net->weights().checksum;
  if (model.is_default_initialisation) {
    spdlog::warn("no weights file at {}: serving the untrained seeded network ({})",
                 config.model.string(), assets->model_version);
  } else {
    spdlog::info("loaded model {} ({}) from {} in {:.0f} ms", assets->model_version,
                 assets->weights_checksum, config.model.string(), watch.ElapsedMs());
  }
  assets->registrar = std::make_unique<const Registrar>(assets->net);

  watch.Restart();
  CadLibrarySettings settings;
  if (config.cad_unit) settings.unit = *config.cad_unit;
  settings.threads = config.workers;
  assets->cad_dir = config.cad_dir;
  assets->cad_library = CadLibrary::LoadDirectory(config.cad_dir, assets->net.get(), settings);
  for (const auto& problem : assets->cad_library.problems()) {
    spdlog::warn("CAD library: skipped {}: {}", problem.file.string(), problem.reason);
  }
  spdlog::info("loaded {} CAD models from {} in {:.0f} ms", assets->cad_library.size(),
               config.cad_dir.string(), watch.ElapsedMs());
  return assets;
}

}  // namespace r3pm::server
