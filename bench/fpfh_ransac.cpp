#include "bench/fpfh_ransac.h"

#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <cstdlib>

#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/geometry/preprocess.h"

namespace r3pm::bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// One point per occupied voxel (the centroid of its points), as Open3D's
// VoxelDownSample, so the features see the surface evenly whatever the density.
Cloud::Ptr Downsample(const Points& points, double voxel) {
  PointCloud dense;
  dense.points = points;
  const PointCloud thin = VoxelDownsample(dense, static_cast<float>(voxel));
  auto cloud = std::make_shared<Cloud>();
  cloud->reserve(static_cast<size_t>(thin.size()));
  for (Eigen::Index i = 0; i < thin.size(); ++i)
    cloud->push_back({thin.points(0, i), thin.points(1, i), thin.points(2, i)});
  return cloud;
}

struct Described {
  Cloud::Ptr cloud;
  Features::Ptr features;
};

Described Describe(const Points& points, double voxel, const FpfhSettings& settings) {
  const Cloud::Ptr cloud = Downsample(points, voxel);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(settings.normal_radius * voxel);
  // Orient normals away from the cloud's centroid: the same rule on both sides,
  // which FPFH's signed angles need.
  Eigen::Vector4f c;
  pcl::compute3DCentroid(*cloud, c);
  ne.setViewPoint(c.x(), c.y(), c.z());
  ne.compute(*normals);
  // A point with fewer than 3 neighbours in the radius has no normal, and so no
  // defined FPFH: it is left out.
  Described out{std::make_shared<Cloud>(), std::make_shared<Features>()};
  auto kept_normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  for (size_t i = 0; i < cloud->size(); ++i) {
    pcl::Normal n = (*normals)[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z))
      continue;
    n.normal_x = -n.normal_x;
    n.normal_y = -n.normal_y;
    n.normal_z = -n.normal_z;
    out.cloud->push_back((*cloud)[i]);
    kept_normals->push_back(n);
  }
  if (out.cloud->size() <= static_cast<size_t>(settings.samples))
    throw Error(ErrorCode::kInvalidArgument, "FPFH: " + std::to_string(out.cloud->size()) + " of " +
                                                 std::to_string(points.cols()) +
                                                 " points keep a normal after downsampling");
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(out.cloud);
  fpfh.setInputNormals(kept_normals);
  fpfh.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  fpfh.setRadiusSearch(settings.feature_radius * voxel);
  fpfh.compute(*out.features);
  return out;
}

}  // namespace

struct FpfhTarget::Impl {
  double voxel = 0;
  Described described;
};

FpfhTarget::FpfhTarget(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FpfhTarget::~FpfhTarget() = default;

std::shared_ptr<const FpfhTarget> FpfhTarget::Build(const Points& target,
                                                    const FpfhSettings& settings) {
  if (target.cols() <= settings.samples)
    throw Error(ErrorCode::kInvalidArgument,
                "FPFH target needs more than " + std::to_string(settings.samples) + " points");
  auto impl = std::make_unique<Impl>();
  impl->voxel = settings.voxel_fraction * BoundingBoxDiagonal(target);
  impl->described = Describe(target, impl->voxel, settings);
  return std::shared_ptr<const FpfhTarget>(new FpfhTarget(std::move(impl)));
}

FpfhResult FpfhRansac(const Points& source, const FpfhTarget& target, const FpfhSettings& settings,
                      uint64_t seed) {
  if (source.cols() <= settings.samples)
    throw Error(ErrorCode::kInvalidArgument,
                "FPFH source needs more than " + std::to_string(settings.samples) + " points");
  const double voxel = target.impl().voxel;
  FpfhResult result;
  Stopwatch watch;
  const Described s = Describe(source, voxel, settings);
  result.features_ms = watch.ElapsedMs();
  watch.Restart();

  pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> ransac;
  ransac.setInputSource(s.cloud);
  ransac.setSourceFeatures(s.features);
  ransac.setInputTarget(target.impl().described.cloud);
  ransac.setTargetFeatures(target.impl().described.features);
  ransac.setMaximumIterations(settings.max_iterations);
  ransac.setNumberOfSamples(settings.samples);
  ransac.setCorrespondenceRandomness(settings.correspondence_randomness);
  ransac.setSimilarityThreshold(static_cast<float>(settings.similarity));
  ransac.setMaxCorrespondenceDistance(settings.inlier_distance * voxel);
  ransac.setInlierFraction(static_cast<float>(settings.inlier_fraction));
  std::srand(static_cast<unsigned>(seed));
  Cloud aligned;
  ransac.align(aligned);
  result.ransac_ms = watch.ElapsedMs();
  const Eigen::Matrix4f t = ransac.getFinalTransformation();
  result.found = ransac.hasConverged() && t.allFinite();
  if (result.found) result.transform = t.cast<double>();
  return result;
}

}  // namespace r3pm::bench
