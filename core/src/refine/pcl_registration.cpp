// The one translation unit that includes PCL (ARCHITECTURE: PCL behind a small
// interface of our own). Everything that depends only on the CAD model - cloud,
// KD-tree, GICP target covariances - is built once in FineTarget::Build; a request
// builds a fresh registration object that points at those shared, read-only parts
// and computes only the source side.
//
// Thread safety, checked against PCL 1.13's code: with setSearchMethodTarget(tree,
// true) neither Registration::initCompute nor CorrespondenceEstimation::initCompute
// calls tree->setInputCloud, and no point representation is set on it, so the
// shared tree is only queried: each call wraps it in its own BoundedKdTreeSearch,
// which answers from our immutable r3pm::KdTree and keeps no per-query state. GICP reads
// target_covariances_ only when they are non-empty, and setInputTarget resets them, hence
// setTargetCovariances after it. The source KD-tree, source covariances and Mahalanobis matrices
// belong to the per-call object.

#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <type_traits>

#include "r3pm/common/error.h"
#include "r3pm/refine/fine_registration.h"

// GCC 12 reports -Warray-bounds false positives from Eigen code inlined into
// PCL's SVD estimation; core/CMakeLists.txt turns that warning off for this file.
#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include "gauss_newton_gicp.h"
#include "pcl_search_adapter.h"

namespace r3pm {
namespace {

using PclPoint = pcl::PointXYZ;
using PclCloud = pcl::PointCloud<PclPoint>;
using SearchTree = pcl::search::KdTree<PclPoint>;
using Gicp = pcl::GeneralizedIterativeClosestPoint<PclPoint, PclPoint>;
using Icp = pcl::IterativeClosestPoint<PclPoint, PclPoint>;
static_assert(std::is_same_v<Covariances, Gicp::MatricesVector>,
              "the covariances the header names are PCL's own type");

// PCL keeps its iteration count protected; the result reports it.
template <typename Registration>
class CountingRegistration final : public Registration {
 public:
  int iterations() const { return this->nr_iterations_; }
};

// PCL's own estimator (k neighbours, singular values replaced by 1, 1, gicp_epsilon),
// so cached target covariances equal those GICP would compute itself.
class TargetCovarianceEstimator final : public Gicp {
 public:
  Covariances Estimate(const PclCloud::ConstPtr& cloud, const SearchTree::Ptr& tree, int k) {
    setCorrespondenceRandomness(k);
    Covariances covariances(cloud->size());
    computeCovariances<PclPoint>(cloud, tree, covariances);
    return covariances;
  }
};

// PCL prints to stderr on recoverable conditions (e.g. too few correspondences),
// which we report through FineResult instead; a server must not spam its log.
void SilencePclConsole() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

bool Finite(double value) {
  return std::isfinite(value);
}

void ValidateSettings(const FineSettings& s, const char* where) {
  const std::string prefix = std::string(where) + ": fine settings ";
  auto fail = [&](const std::string& what) {
    throw Error(ErrorCode::kInvalidArgument, prefix + what);
  };
  if (s.method != FineMethod::kNone && s.method != FineMethod::kGicp &&
      s.method != FineMethod::kIcp)
    fail("method: unknown value " + std::to_string(static_cast<int>(s.method)));
  if (s.gicp_solver != GicpSolver::kBfgs && s.gicp_solver != GicpSolver::kGaussNewton)
    fail("gicp_solver: unknown value " + std::to_string(static_cast<int>(s.gicp_solver)));
  if (!Finite(s.max_correspondence_distance) || s.max_correspondence_distance <= 0.0)
    fail("max_correspondence_distance must be finite and > 0, got " +
         std::to_string(s.max_correspondence_distance));
  if (s.max_iterations < 1)
    fail("max_iterations must be >= 1, got " + std::to_string(s.max_iterations));
  // GICP divides by both epsilons, so they must be strictly positive.
  if (!Finite(s.transformation_epsilon) || s.transformation_epsilon <= 0.0)
    fail("transformation_epsilon must be finite and > 0, got " +
         std::to_string(s.transformation_epsilon));
  if (!Finite(s.rotation_epsilon) || s.rotation_epsilon <= 0.0)
    fail("rotation_epsilon must be finite and > 0, got " + std::to_string(s.rotation_epsilon));
  if (!Finite(s.euclidean_fitness_epsilon) || s.euclidean_fitness_epsilon < 0.0)
    fail("euclidean_fitness_epsilon must be finite and >= 0, got " +
         std::to_string(s.euclidean_fitness_epsilon));
  // Fewer than 3 neighbours give no plane; PCL would then invert singular matrices.
  if (s.covariance_neighbors < 3)
    fail("covariance_neighbors must be >= 3, got " + std::to_string(s.covariance_neighbors));
}

// Counts, finiteness and PCL's int indices; `transform` (identity for the target)
// is applied first so that a valid pose that overflows float is caught too.
void ValidatePoints(const Points& points, const Eigen::Matrix4f& transform, Eigen::Index minimum,
                    const std::string& what) {
  if (points.cols() < minimum)
    throw Error(ErrorCode::kInvalidArgument, what + ": needs at least " + std::to_string(minimum) +
                                                 " points, got " + std::to_string(points.cols()));
  if (points.cols() > std::numeric_limits<int>::max())
    throw Error(ErrorCode::kInvalidArgument,
                what + ": too many points (" + std::to_string(points.cols()) + ")");
  const Eigen::Matrix3f rotation = transform.topLeftCorner<3, 3>();
  const Eigen::Vector3f translation = transform.topRightCorner<3, 1>();
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!points.col(i).allFinite())
      throw Error(ErrorCode::kInvalidArgument,
                  what + ": point " + std::to_string(i) + " has a NaN or infinite coordinate");
    if (!(rotation * points.col(i) + translation).allFinite())
      throw Error(ErrorCode::kInvalidArgument, what + ": point " + std::to_string(i) +
                                                   " overflows float after the initial transform");
  }
}

void ValidateRigid(const Eigen::Matrix4f& transform) {
  if (!transform.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "RefineAlignment: initial transform has a NaN or infinite entry");
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>().cast<double>();
  const Eigen::RowVector4d bottom = transform.row(3).cast<double>();
  constexpr double kTolerance = 1e-3;
  if ((bottom - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kTolerance ||
      (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > kTolerance ||
      r.determinant() < 0.0)
    throw Error(ErrorCode::kInvalidArgument,
                "RefineAlignment: initial transform is not a rigid transform (rotation must be "
                "orthonormal with determinant +1, bottom row 0 0 0 1)");
}

PclCloud::Ptr ToPcl(const Points& points) {
  auto cloud = std::make_shared<PclCloud>();
  cloud->resize(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    (*cloud)[static_cast<size_t>(i)] = PclPoint(points(0, i), points(1, i), points(2, i));
  cloud->width = static_cast<uint32_t>(points.cols());
  cloud->height = 1;
  cloud->is_dense = true;
  return cloud;
}

}  // namespace

struct FineTarget::Impl {
  PclCloud::ConstPtr cloud;
  std::shared_ptr<KdTreeSearch> tree;        // queried only, never rebuilt after Build
  std::shared_ptr<Covariances> covariances;  // non-const only because PCL's setter wants it
  int covariance_neighbors = 0;
  RadiusGrid grid;
};

FineTarget::FineTarget(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FineTarget::~FineTarget() = default;
const KdTree& FineTarget::tree() const {
  return impl_->tree->tree();
}
const Covariances& FineTarget::covariances() const {
  return *impl_->covariances;
}
const RadiusGrid& FineTarget::grid() const {
  return impl_->grid;
}

std::shared_ptr<const FineTarget> FineTarget::Build(const Points& target,
                                                    const FineSettings& settings) {
  SilencePclConsole();
  ValidateSettings(settings, "FineTarget::Build");
  ValidatePoints(target, Eigen::Matrix4f::Identity(), settings.covariance_neighbors,
                 "FineTarget::Build: target cloud");
  auto impl = std::make_unique<Impl>();
  impl->cloud = ToPcl(target);
  impl->tree = std::make_shared<KdTreeSearch>();
  impl->tree->setInputCloud(impl->cloud);
  impl->covariance_neighbors = settings.covariance_neighbors;
  TargetCovarianceEstimator estimator;
  impl->covariances = std::make_shared<Covariances>(
      estimator.Estimate(impl->cloud, impl->tree, settings.covariance_neighbors));
  // A distance wide against the sample's spacing lists too much for a grid;
  // the KD-tree answers the same, only slower.
  try {
    impl->grid = RadiusGrid(target, static_cast<float>(settings.max_correspondence_distance));
  } catch (const Error&) {
    impl->grid = RadiusGrid();
  }
  return std::shared_ptr<const FineTarget>(new FineTarget(std::move(impl)));
}

struct FineSource::Impl {
  Points points;  // for the per-call check that the initial pose keeps them finite
  PclCloud::ConstPtr cloud;
  SearchTree::Ptr tree;
  std::shared_ptr<Covariances> covariances;  // null unless built for GICP
  FineMethod method = FineMethod::kNone;
  int covariance_neighbors = 0;
};

FineSource::FineSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FineSource::~FineSource() = default;
const Points& FineSource::points() const {
  return impl_->points;
}
const Covariances* FineSource::covariances() const {
  return impl_->covariances.get();
}

namespace {

Eigen::Index MinimumSourcePoints(const FineSettings& settings) {
  switch (settings.method) {
    case FineMethod::kGicp:
      return settings.covariance_neighbors;
    case FineMethod::kIcp:
      return 3;
    case FineMethod::kNone:
      return 1;
  }
  return 1;
}

}  // namespace

std::shared_ptr<const FineSource> FineSource::Build(const Points& source,
                                                    const FineSettings& settings) {
  SilencePclConsole();
  ValidateSettings(settings, "FineSource::Build");
  ValidatePoints(
      source, Eigen::Matrix4f::Identity(), MinimumSourcePoints(settings),
      std::string("FineSource::Build: source cloud (") + ToString(settings.method) + ")");
  auto impl = std::make_unique<Impl>();
  impl->points = source;
  impl->cloud = ToPcl(source);
  impl->method = settings.method;
  impl->covariance_neighbors = settings.covariance_neighbors;
  if (settings.method != FineMethod::kNone) {
    impl->tree = std::make_shared<KdTreeSearch>();
    impl->tree->setInputCloud(impl->cloud);
  }
  if (settings.method == FineMethod::kGicp) {
    TargetCovarianceEstimator estimator;  // PCL's own estimator: the covariances GICP would compute
    impl->covariances = std::make_shared<Covariances>(
        estimator.Estimate(impl->cloud, impl->tree, settings.covariance_neighbors));
  }
  return std::shared_ptr<const FineSource>(new FineSource(std::move(impl)));
}

namespace {

// Shared by GICP and ICP: wires the cached source and target in, aligns, and reads the result.
template <typename Registration>
FineResult Align(Registration& registration, const FineSource::Impl& source,
                 const FineTarget::Impl& target, const Eigen::Matrix4f& initial,
                 const FineSettings& settings) {
  registration.setInputSource(source.cloud);
  registration.setSearchMethodSource(source.tree, /*force_no_recompute=*/true);
  registration.setSearchMethodTarget(
      std::make_shared<BoundedKdTreeSearch>(
          target.tree, static_cast<float>(settings.max_correspondence_distance)),
      /*force_no_recompute=*/true);
  registration.setInputTarget(target.cloud);
  registration.setMaxCorrespondenceDistance(settings.max_correspondence_distance);
  registration.setMaximumIterations(settings.max_iterations);
  registration.setEuclideanFitnessEpsilon(settings.euclidean_fitness_epsilon);
  if constexpr (!std::is_base_of_v<Gicp, Registration>) {
    // PCL's ICP compares the squared translation change; GICP the change itself.
    registration.setTransformationEpsilon(settings.transformation_epsilon *
                                          settings.transformation_epsilon);
  } else {
    registration.setTransformationEpsilon(settings.transformation_epsilon);
    registration.setSourceCovariances(source.covariances);  // after setInputSource, which resets
    registration.setTargetCovariances(target.covariances);  // after setInputTarget, which resets
    registration.setCorrespondenceRandomness(settings.covariance_neighbors);
    registration.setRotationEpsilon(settings.rotation_epsilon);
  }
  PclCloud aligned;
  registration.align(aligned, initial);

  FineResult result;
  result.iterations = registration.iterations();
  result.transform = registration.getFinalTransformation();
  if (!result.transform.allFinite()) {
    result.transform = initial;
    result.converged = false;
  } else {
    result.converged = registration.hasConverged() && result.iterations < settings.max_iterations;
  }
  const double max_range = settings.max_correspondence_distance;
  const double mse = registration.getFitnessScore(max_range * max_range);  // PCL compares d^2
  result.mean_squared_error =
      mse == std::numeric_limits<double>::max() ? std::numeric_limits<double>::infinity() : mse;
  return result;
}

}  // namespace

FineResult RefineAlignment(const FineSource& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings) {
  SilencePclConsole();
  ValidateSettings(settings, "RefineAlignment");
  ValidateRigid(initial);
  const FineSource::Impl& s = source.impl();
  ValidatePoints(s.points, initial, MinimumSourcePoints(settings),
                 std::string("RefineAlignment: source cloud (") + ToString(settings.method) + ")");
  if (settings.method == FineMethod::kNone) {
    FineResult result;
    result.transform = initial;
    result.converged = true;
    return result;
  }
  if (!s.tree || (settings.method == FineMethod::kGicp &&
                  (!s.covariances || s.covariance_neighbors != settings.covariance_neighbors)))
    throw Error(ErrorCode::kInvalidArgument,
                std::string("RefineAlignment: the prepared source was built for ") +
                    ToString(s.method) + " with " + std::to_string(s.covariance_neighbors) +
                    " covariance neighbours, not for " + ToString(settings.method) + " with " +
                    std::to_string(settings.covariance_neighbors));
  if (settings.method == FineMethod::kGicp) {
    if (settings.gicp_solver == GicpSolver::kGaussNewton)
      return GaussNewtonGicp(source, target, initial, settings);
    CountingRegistration<Gicp> registration;
    return Align(registration, s, target.impl(), initial, settings);
  }
  CountingRegistration<Icp> registration;
  return Align(registration, s, target.impl(), initial, settings);
}

FineResult RefineAlignment(const Points& source, const FineTarget& target,
                           const Eigen::Matrix4f& initial, const FineSettings& settings) {
  // Check the cheap arguments before building anything on the source.
  ValidateSettings(settings, "RefineAlignment");
  ValidateRigid(initial);
  return RefineAlignment(*FineSource::Build(source, settings), target, initial, settings);
}

}  // namespace r3pm
