#include "micro_world.h"

#include "r3pm/geometry/preprocess.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/model_loading.h"

namespace r3pm::micro {
namespace {

constexpr const char* kCadId = "angle_bracket";  // the part the sample scan shows
constexpr uint64_t kSeed = 1;

}  // namespace

MicroWorld::MicroWorld() : cad_dir_(R3PM_MICRO_CAD_DIR) {
  const std::filesystem::path model_path = R3PM_MICRO_MODEL;
  LoadedModel model = LoadModelOrDefault(model_path, /*allow_fallback=*/true);
  net_ = std::move(model.net);
  untrained_ = model.is_default_initialisation;
  model_description_ =
      untrained_ ? "UNTRAINED seeded weights (" + model_path.string() +
                       " is missing): timings hold, the GICP start is not a trained estimate"
                 : model_path.string() + " (" + net_->weights().model_version + ", " +
                       net_->weights().checksum + ")";
  phi_ = PhiNetFromWeights(net_->weights());
  param_ = ParamNetFromWeights(net_->weights());
  cad_mesh_ = ReadMesh(cad_dir_ / (std::string(kCadId) + ".ply"));
  scan_ = ReadPointCloud(R3PM_MICRO_SCAN);
}

const StageInputs& MicroWorld::Inputs(Eigen::Index n) {
  auto& slot = inputs_[n];
  if (slot) return *slot;
  auto in = std::make_unique<StageInputs>();
  CadLibrarySettings settings;
  settings.network_points = n;
  settings.threads = kThreads;
  in->cad = CadLibrary::BuildModel(kCadId, cad_mesh_, net_.get(), settings);
  // The Registrar's preprocessing without an initial guess: into the CAD
  // model's unit sphere, then centroid-aligned.
  PointCloud normalized;
  normalized.points = in->cad->normalization.Apply(scan_.points);
  normalized.points.colwise() -= Centroid(normalized.points);
  in->source = Subsample(normalized, n, SubsampleMethod::kFarthest, kSeed).points;
  in->fine_source = Subsample(normalized, n, SubsampleMethod::kRandom, kSeed).points;
  NetWorkspace workspace;
  in->coarse = net_->Register(in->source, in->cad->network_points, in->cad->network_features,
                              kCoarseIterations, workspace, kThreads)
                   .transform;
  slot = std::move(in);
  return *slot;
}

}  // namespace r3pm::micro
