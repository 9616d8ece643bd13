#include "r3pm/geometry/preprocess.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm {
namespace {

void CheckNormalsMatch(const PointCloud& cloud, const char* caller) {
  if (cloud.normals.cols() != 0 && cloud.normals.cols() != cloud.points.cols())
    throw Error(ErrorCode::kInvalidArgument,
                std::string(caller) + ": cloud has " + std::to_string(cloud.points.cols()) +
                    " points but " + std::to_string(cloud.normals.cols()) + " normals");
}

void CheckNonEmptyFinite(const Points& points, const char* caller) {
  if (points.cols() == 0)
    throw Error(ErrorCode::kInvalidArgument, std::string(caller) + ": cloud is empty");
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      throw Error(
          ErrorCode::kInvalidArgument,
          std::string(caller) + ": point " + std::to_string(i) + " has a non-finite coordinate");
}

using VoxelKey = std::array<int32_t, 3>;

}  // namespace

Eigen::Index DropNonFinite(PointCloud& cloud) {
  CheckNormalsMatch(cloud, "DropNonFinite");
  const bool normals = cloud.has_normals();
  const Eigen::Index n = cloud.size();
  Eigen::Index kept = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!cloud.points.col(i).allFinite()) continue;
    if (kept != i) {
      cloud.points.col(kept) = cloud.points.col(i);
      if (normals) cloud.normals.col(kept) = cloud.normals.col(i);
    }
    ++kept;
  }
  cloud.points.conservativeResize(3, kept);
  if (normals) cloud.normals.conservativeResize(3, kept);
  return n - kept;
}

PointCloud VoxelDownsample(const PointCloud& cloud, float voxel) {
  if (!(voxel > 0.0f) || !std::isfinite(voxel))
    throw Error(
        ErrorCode::kInvalidArgument,
        "VoxelDownsample: voxel size must be positive and finite, got " + std::to_string(voxel));
  CheckNormalsMatch(cloud, "VoxelDownsample");
  if (cloud.empty()) return {};
  CheckNonEmptyFinite(cloud.points, "VoxelDownsample");

  // The grid starts at the cloud's minimum corner, so the cell count depends on
  // the extent only, not on how far from the origin the part sits.
  const Eigen::Vector3d lo = cloud.points.rowwise().minCoeff().cast<double>();
  const Eigen::Vector3d hi = cloud.points.rowwise().maxCoeff().cast<double>();
  const Eigen::Vector3d cells = (hi - lo) / static_cast<double>(voxel);
  if (cells.maxCoeff() >= static_cast<double>(std::numeric_limits<int32_t>::max()))
    throw Error(ErrorCode::kInvalidArgument,
                "VoxelDownsample: voxel size " + std::to_string(voxel) +
                    " is too small for the cloud's extent " + std::to_string((hi - lo).maxCoeff()) +
                    " (more than 2^31 cells per axis)");

  const Eigen::Index n = cloud.size();
  std::vector<VoxelKey> keys(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d cell =
        ((cloud.points.col(i).cast<double>() - lo) / static_cast<double>(voxel)).array().floor();
    keys[static_cast<size_t>(i)] = {static_cast<int32_t>(cell.x()), static_cast<int32_t>(cell.y()),
                                    static_cast<int32_t>(cell.z())};
  }
  // Sorting by key groups each voxel's points and fixes the output order
  // (lexicographic in x, y, z cell), independent of the input order's quirks.
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return keys[static_cast<size_t>(a)] < keys[static_cast<size_t>(b)];
  });

  const bool normals = cloud.has_normals();
  PointCloud out;
  out.points.resize(3, n);
  if (normals) out.normals.resize(3, n);
  Eigen::Index voxels = 0;
  for (size_t begin = 0; begin < order.size();) {
    size_t end = begin + 1;
    while (end < order.size() && keys[order[end]] == keys[order[begin]]) ++end;
    Eigen::Vector3d point_sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero();
    for (size_t k = begin; k < end; ++k) {
      point_sum += cloud.points.col(order[k]).cast<double>();
      if (normals) normal_sum += cloud.normals.col(order[k]).cast<double>();
    }
    out.points.col(voxels) = (point_sum / static_cast<double>(end - begin)).cast<float>();
    if (normals) {
      // Opposite normals (a thin wall inside one voxel) cancel; keep the first
      // point's normal then rather than a zero or NaN vector.
      const double length = normal_sum.norm();
      out.normals.col(voxels) = length > 1e-12 ? (normal_sum / length).cast<float>()
                                               : Eigen::Vector3f(cloud.normals.col(order[begin]));
    }
    ++voxels;
    begin = end;
  }
  out.points.conservativeResize(3, voxels);
  if (normals) out.normals.conservativeResize(3, voxels);
  return out;
}

PointCloud Subsample(const PointCloud& cloud, Eigen::Index n, SubsampleMethod method,
                     uint64_t seed) {
  if (n <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "Subsample: target count must be positive, got " + std::to_string(n));
  CheckNormalsMatch(cloud, "Subsample");
  if (cloud.size() <= n) return cloud;
  if (method == SubsampleMethod::kFarthest)
    return Select(cloud, FarthestPointIndices(cloud.points, n, seed));
  std::vector<Eigen::Index> indices = RandomIndices(cloud.size(), n, seed);
  // Keep the scan's own order (scan lines, memory locality).
  std::sort(indices.begin(), indices.end());
  return Select(cloud, indices);
}

Eigen::Vector3f Centroid(const Points& points) {
  CheckNonEmptyFinite(points, "Centroid");
  return (points.cast<double>().rowwise().sum() / static_cast<double>(points.cols())).cast<float>();
}

float BoundingBoxDiagonal(const Points& points) {
  CheckNonEmptyFinite(points, "BoundingBoxDiagonal");
  return static_cast<float>(
      (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).cast<double>().norm());
}

Similarity UnitSphereNormalization(const Points& cad) {
  CheckNonEmptyFinite(cad, "UnitSphereNormalization");
  const Eigen::Vector3d c = cad.cast<double>().rowwise().sum() / static_cast<double>(cad.cols());
  double radius = 0.0;
  for (Eigen::Index i = 0; i < cad.cols(); ++i)
    radius = std::max(radius, (cad.col(i).cast<double>() - c).norm());
  // Within a few float ulps of the centroid's magnitude the points are one point.
  const double resolution = 8.0 * std::numeric_limits<float>::epsilon() * c.cwiseAbs().maxCoeff();
  if (!(radius > resolution) || radius < static_cast<double>(std::numeric_limits<float>::min()))
    throw Error(ErrorCode::kInvalidArgument,
                "UnitSphereNormalization: degenerate CAD cloud of " + std::to_string(cad.cols()) +
                    " points, max distance to the centroid is " + std::to_string(radius));
  const double s = 1.0 / radius;
  Similarity normalization;
  normalization.scale = static_cast<float>(s);
  normalization.translation = (-s * c).cast<float>();
  return normalization;
}

}  // namespace r3pm
