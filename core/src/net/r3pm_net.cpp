#include "r3pm/net/r3pm_net.h"

#include "r3pm/common/error.h"
#include "r3pm/net/features.h"
#include "r3pm/net/kabsch.h"
#include "r3pm/net/local_context.h"
#include "r3pm/net/matching.h"
#include "r3pm/net/param_net.h"
#include "workspace.h"

namespace r3pm {

NetWorkspace::NetWorkspace() : buffers_(std::make_unique<Buffers>()) {}
NetWorkspace::~NetWorkspace() = default;
NetWorkspace::NetWorkspace(NetWorkspace&&) noexcept = default;
NetWorkspace& NetWorkspace::operator=(NetWorkspace&&) noexcept = default;

struct R3pmNet::Layers {
  PhiNet phi;
  LocalContextNet local;  // empty in the paper's variant
  ParamNet param;
};

namespace {

void CheckCloud(const Points& points, const char* what) {
  if (points.cols() == 0)
    throw Error(ErrorCode::kInvalidArgument,
                std::string("R3PM-Net: the ") + what + " cloud is empty");
  if (!points.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                std::string("R3PM-Net: the ") + what + " cloud has non-finite coordinates");
}

}  // namespace

R3pmNet::R3pmNet(Weights weights) : weights_(std::move(weights)) {
  ValidateWeights(weights_);
  auto layers = std::make_shared<Layers>();
  layers->phi = PhiNetFromWeights(weights_);
  layers->local = LocalContextNetFromWeights(weights_);
  layers->param = ParamNetFromWeights(weights_);
  layers_ = std::move(layers);
}

std::shared_ptr<const R3pmNet> R3pmNet::Load(const std::filesystem::path& path) {
  return std::make_shared<const R3pmNet>(LoadWeights(path));
}

Eigen::MatrixXf R3pmNet::Features(const Points& points, int threads) const {
  CheckCloud(points, "input");
  const Eigen::Index phi_dim = layers_->phi.feature_dim();
  Eigen::MatrixXf features(phi_dim + layers_->local.dim(), points.cols());
  PhiScratch scratch;
  PhiFeatures(layers_->phi, points, threads, scratch, features.topRows(phi_dim));
  if (layers_->local.dim() > 0)
    LocalContextFeatures(layers_->local, points, threads,
                         features.bottomRows(layers_->local.dim()));
  return features;
}

CoarseResult R3pmNet::Register(const Points& source, const Points& cad,
                               const Eigen::MatrixXf& cad_features, int iterations,
                               NetWorkspace& workspace, int threads, float converged_step) const {
  CheckCloud(source, "source");
  CheckCloud(cad, "CAD");
  const Eigen::Index phi_dim = layers_->phi.feature_dim(), local_dim = layers_->local.dim();
  if (cad_features.rows() != phi_dim + local_dim || cad_features.cols() != cad.cols())
    throw Error(ErrorCode::kInvalidArgument,
                "R3PM-Net: CAD features are " + std::to_string(cad_features.rows()) + " x " +
                    std::to_string(cad_features.cols()) + ", expected " +
                    std::to_string(phi_dim + local_dim) + " x " + std::to_string(cad.cols()) +
                    " (Features(cad))");
  if (iterations < 1 || iterations > kMaxCoarseIterations)
    throw Error(ErrorCode::kInvalidArgument, "R3PM-Net: iterations must be in 1.." +
                                                 std::to_string(kMaxCoarseIterations) + ", got " +
                                                 std::to_string(iterations));
  NetWorkspace::Buffers& ws = workspace.buffers();
  const Eigen::Index n = source.cols(), m = cad.cols();
  auto features = ws.source_features.Shape(phi_dim + local_dim, n);
  // Local context does not depend on the pose: once per call, from the source
  // as given, and so does its share of every iteration's affinity.
  auto context_product = ws.context_product.Shape(local_dim > 0 ? n : 0, local_dim > 0 ? m : 0);
  if (local_dim > 0) {
    LocalContextFeatures(layers_->local, source, threads, features.bottomRows(local_dim));
    FixedChannelProduct(features, cad_features, local_dim, context_product, threads);
  }
  auto assignment = ws.assignment.Shape(n, m);
  Points& moved = ws.moved_source;
  moved = source;

  CoarseResult result;
  for (int it = 0; it < iterations; ++it) {
    CoarseIteration step;
    const MatchParameters params =
        PredictMatchParameters(layers_->param, moved, cad, threads, ws.param);
    PhiFeatures(layers_->phi, moved, threads, ws.phi, features.topRows(phi_dim));
    FeatureAffinity(features, cad_features, params, local_dim, context_product, assignment,
                    threads);
    SinkhornInPlace(assignment, weights_.architecture.sinkhorn_iterations, threads);
    EstimateCorrespondences(assignment, cad, ws.correspondences);
    const Correspondences& c = ws.correspondences;
    step.beta = params.beta;
    step.alpha = params.alpha;
    step.matched_mass = c.weights.sum() / static_cast<float>(n);
    // RPMNet solves from the original source each time, not from the moved one.
    if (KabschDegeneracy(source, c.targets, c.weights).empty()) {
      result.transform = WeightedKabsch(source, c.targets, c.weights);
    } else {
      step.solved = false;  // keep the previous estimate; the next iteration retries
    }
    step.transform = result.transform;
    const Points placed = (result.transform.topLeftCorner<3, 3>() * source).colwise() +
                          result.transform.topRightCorner<3, 1>();
    // `moved` is still where the previous estimate put the source.
    const bool settled = step.solved && converged_step > 0.0f &&
                         (placed - moved).colwise().norm().maxCoeff() <= converged_step;
    moved = placed;
    result.iterations.push_back(step);
    if (settled) break;
  }
  result.match_weights = ws.correspondences.weights;
  if (local_dim > 0) result.source_context = features.bottomRows(local_dim);
  return result;
}

}  // namespace r3pm
