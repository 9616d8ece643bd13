#include "bench/fpfh_ransac.h"

#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include <cstdlib>

#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm::bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

Cloud::Ptr ToPcl(const Points& points, Eigen::Index n, uint64_t seed) {
  const auto indices = RandomIndices(points.cols(), std::min(n, points.cols()), seed);
  auto cloud = std::make_shared<Cloud>();
  cloud->reserve(indices.size());
  for (const Eigen::Index i : indices) cloud->push_back({points(0, i), points(1, i), points(2, i)});
  return cloud;
}

Features::Ptr ComputeFpfh(const Cloud::Ptr& cloud, const FpfhSettings& settings) {
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setKSearch(settings.normal_neighbors);
  // Orient normals away from the cloud's centroid: the same rule on both sides,
  // which FPFH's signed angles need.
  Eigen::Vector4f c;
  pcl::compute3DCentroid(*cloud, c);
  ne.setViewPoint(c.x(), c.y(), c.z());
  ne.compute(*normals);
  for (auto& n : normals->points) {
    n.normal_x = -n.normal_x;
    n.normal_y = -n.normal_y;
    n.normal_z = -n.normal_z;
  }
  auto features = std::make_shared<Features>();
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(cloud);
  fpfh.setInputNormals(normals);
  fpfh.setSearchMethod(tree);
  fpfh.setRadiusSearch(settings.feature_radius);
  fpfh.compute(*features);
  return features;
}

}  // namespace

struct FpfhTarget::Impl {
  Cloud::Ptr cloud;
  Features::Ptr features;
};

FpfhTarget::FpfhTarget(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FpfhTarget::~FpfhTarget() = default;

std::shared_ptr<const FpfhTarget> FpfhTarget::Build(const Points& target,
                                                    const FpfhSettings& settings, uint64_t seed) {
  if (target.cols() <= settings.normal_neighbors)
    throw Error(
        ErrorCode::kInvalidArgument,
        "FPFH target needs more than " + std::to_string(settings.normal_neighbors) + " points");
  auto impl = std::make_unique<Impl>();
  impl->cloud = ToPcl(target, settings.points, seed);
  impl->features = ComputeFpfh(impl->cloud, settings);
  return std::shared_ptr<const FpfhTarget>(new FpfhTarget(std::move(impl)));
}

FpfhResult FpfhRansac(const Points& source, const FpfhTarget& target, const FpfhSettings& settings,
                      uint64_t seed) {
  if (source.cols() <= settings.normal_neighbors)
    throw Error(
        ErrorCode::kInvalidArgument,
        "FPFH source needs more than " + std::to_string(settings.normal_neighbors) + " points");
  FpfhResult result;
  Stopwatch watch;
  const Cloud::Ptr cloud = ToPcl(source, settings.points, seed);
  const Features::Ptr features = ComputeFpfh(cloud, settings);
  result.features_ms = watch.ElapsedMs();
  watch.Restart();

  pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> ransac;
  ransac.setInputSource(cloud);
  ransac.setSourceFeatures(features);
  ransac.setInputTarget(target.impl().cloud);
  ransac.setTargetFeatures(target.impl().features);
  ransac.setMaximumIterations(settings.max_iterations);
  ransac.setNumberOfSamples(settings.samples);
  ransac.setCorrespondenceRandomness(settings.correspondence_randomness);
  ransac.setSimilarityThreshold(static_cast<float>(settings.similarity));
  ransac.setMaxCorrespondenceDistance(settings.inlier_distance);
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
