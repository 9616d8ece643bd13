#include "bench/open3d_baselines.h"

#include <omp.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/FastGlobalRegistration.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Random.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"

namespace r3pm::bench {
namespace {

namespace o3g = open3d::geometry;
namespace o3r = open3d::pipelines::registration;

// Open3D's build is for baseline x86-64 (16-byte Eigen alignment), this one for
// AVX (32): data cross only as std::vector<Eigen::Vector3d> (8-byte aligned
// either way), Open3D's unaligned Matrix4d_u and objects it allocates and frees
// itself (the features).
std::shared_ptr<o3g::PointCloud> ToOpen3d(const Points& points) {
  auto cloud = std::make_shared<o3g::PointCloud>();
  cloud->points_.reserve(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    cloud->points_.push_back(points.col(i).cast<double>());
  return cloud;
}

struct Prepared {
  std::shared_ptr<o3g::PointCloud> cloud;  // downsampled, with normals
  std::shared_ptr<o3r::Feature> features;
};

Prepared Prepare(const Points& points, double voxel, const Open3dSettings& settings) {
  Prepared p;
  p.cloud = ToOpen3d(points)->VoxelDownSample(voxel);
  p.cloud->EstimateNormals(
      o3g::KDTreeSearchParamHybrid(settings.normal_radius * voxel, settings.normal_neighbors));
  p.features = o3r::ComputeFPFHFeature(
      *p.cloud,
      o3g::KDTreeSearchParamHybrid(settings.feature_radius * voxel, settings.feature_neighbors));
  return p;
}

// Open3D's loops use OpenMP; the calling thread's team size is set for the
// call and restored after, so other methods' libraries see what they saw.
// Open3D 0.16 sizes its teams by omp_get_max_threads() only when OMP_NUM_THREADS
// or OMP_DYNAMIC is in the environment (it reads it on every call), else by the
// physical cores, whatever omp_set_num_threads said: the variable is set if
// missing (libgomp has read its environment already; only Open3D looks).
class OmpThreads {
 public:
  explicit OmpThreads(int threads) : previous_(omp_get_max_threads()) {
    if (!std::getenv("OMP_NUM_THREADS") && !std::getenv("OMP_DYNAMIC"))
      setenv("OMP_NUM_THREADS", std::to_string(previous_).c_str(), 0);
    omp_set_num_threads(std::max(1, threads));
  }
  ~OmpThreads() { omp_set_num_threads(previous_); }
  OmpThreads(const OmpThreads&) = delete;
  OmpThreads& operator=(const OmpThreads&) = delete;

 private:
  int previous_;
};

}  // namespace

struct Open3dTarget::Impl {
  double voxel = 0;
  Prepared prepared;
};

Open3dTarget::Open3dTarget(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Open3dTarget::~Open3dTarget() = default;
double Open3dTarget::voxel() const {
  return impl_->voxel;
}
Eigen::Index Open3dTarget::points() const {
  return static_cast<Eigen::Index>(impl_->prepared.cloud->points_.size());
}

std::shared_ptr<const Open3dTarget> Open3dTarget::Build(const Points& target, double voxel_fraction,
                                                        const Open3dSettings& settings) {
  if (target.cols() < 3)
    throw Error(ErrorCode::kInvalidArgument, "Open3D target needs at least 3 points");
  const OmpThreads threads(settings.threads);
  auto impl = std::make_unique<Impl>();
  const auto cloud = ToOpen3d(target);
  impl->voxel = voxel_fraction * (cloud->GetMaxBound() - cloud->GetMinBound()).norm();
  if (!(impl->voxel > 0)) throw Error(ErrorCode::kInvalidArgument, "Open3D target has no extent");
  impl->prepared = Prepare(target, impl->voxel, settings);
  return std::shared_ptr<const Open3dTarget>(new Open3dTarget(std::move(impl)));
}

int Open3dSeed(uint64_t seed) {
  return static_cast<int>(seed % 2147483647u);
}

Open3dResult Open3dRegister(Open3dGlobal global, const Points& source, const Open3dTarget& target,
                            const Open3dSettings& settings, uint64_t seed) {
  if (source.cols() < 3)
    throw Error(ErrorCode::kInvalidArgument, "Open3D source needs at least 3 points");
  const OmpThreads threads(settings.threads);
  const double voxel = target.voxel();
  const Prepared& t = target.impl().prepared;
  Open3dResult result;
  Stopwatch watch;
  const Prepared s = Prepare(source, voxel, settings);
  result.features_ms = watch.ElapsedMs();

  watch.Restart();
  open3d::utility::random::Seed(Open3dSeed(seed));
  o3r::RegistrationResult coarse;
  if (global == Open3dGlobal::kRansac) {
    const double distance = settings.ransac_distance * voxel;
    const o3r::CorrespondenceCheckerBasedOnEdgeLength edges(settings.edge_length);
    const o3r::CorrespondenceCheckerBasedOnDistance near(distance);
    coarse = o3r::RegistrationRANSACBasedOnFeatureMatching(
        *s.cloud, *t.cloud, *s.features, *t.features, /*mutual_filter=*/false, distance,
        o3r::TransformationEstimationPointToPoint(false), 3, {edges, near},
        o3r::RANSACConvergenceCriteria(settings.ransac_iterations, settings.ransac_confidence));
  } else {
    o3r::FastGlobalRegistrationOption option;
    option.maximum_correspondence_distance_ = settings.fgr_distance * voxel;
    option.decrease_mu_ = settings.fgr_decrease_mu;
    coarse = o3r::FastGlobalRegistrationBasedOnFeatureMatching(*s.cloud, *t.cloud, *s.features,
                                                               *t.features, option);
  }
  result.global_ms = watch.ElapsedMs();
  result.global_fitness = coarse.fitness_;

  watch.Restart();
  const o3r::RegistrationResult fine = o3r::RegistrationICP(
      *s.cloud, *t.cloud, settings.icp_distance * voxel, coarse.transformation_,
      o3r::TransformationEstimationPointToPlane(), o3r::ICPConvergenceCriteria());
  result.icp_ms = watch.ElapsedMs();
  result.transform = fine.transformation_;
  return result;
}

}  // namespace r3pm::bench
