// A random plane through the cloud, placed at the quantile that keeps the asked
// fraction: a part cut off by the fixture or the sensor's field of view.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm {

std::vector<Eigen::Index> PlaneCropIndices(const Points& points, double keep_fraction, Rng& rng) {
  if (!(keep_fraction > 0.0 && keep_fraction <= 1.0))
    throw Error(
        ErrorCode::kInvalidArgument,
        "PlaneCropIndices: keep_fraction must be in (0, 1], got " + std::to_string(keep_fraction));
  if (!points.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "PlaneCropIndices: points contain a NaN or infinite coordinate");
  const Eigen::Vector3d normal = RandomUnitVector(rng);
  const Eigen::Index count = points.cols();
  const auto keep = std::clamp<Eigen::Index>(
      static_cast<Eigen::Index>(std::llround(keep_fraction * static_cast<double>(count))),
      std::min<Eigen::Index>(count, 1), count);

  std::vector<double> height(static_cast<size_t>(count));
  for (Eigen::Index i = 0; i < count; ++i)
    height[static_cast<size_t>(i)] = normal.dot(points.col(i).cast<double>());
  std::vector<Eigen::Index> order(static_cast<size_t>(count));
  for (Eigen::Index i = 0; i < count; ++i) order[static_cast<size_t>(i)] = i;
  // Ties broken by index so the result does not depend on the sort implementation.
  const auto below = [&](Eigen::Index a, Eigen::Index b) {
    const double ha = height[static_cast<size_t>(a)];
    const double hb = height[static_cast<size_t>(b)];
    return ha < hb || (ha == hb && a < b);
  };
  if (keep < count) std::nth_element(order.begin(), order.begin() + keep, order.end(), below);
  order.resize(static_cast<size_t>(keep));
  std::sort(order.begin(), order.end());
  return order;
}

PointCloud CropByPlane(const PointCloud& cloud, double keep_fraction, uint64_t seed) {
  Rng rng(seed);
  const std::vector<Eigen::Index> kept = PlaneCropIndices(cloud.points, keep_fraction, rng);
  const bool normals = cloud.has_normals();
  PointCloud out;
  out.points.resize(3, static_cast<Eigen::Index>(kept.size()));
  if (normals) out.normals.resize(3, static_cast<Eigen::Index>(kept.size()));
  for (size_t i = 0; i < kept.size(); ++i) {
    const auto column = static_cast<Eigen::Index>(i);
    out.points.col(column) = cloud.points.col(kept[i]);
    if (normals) out.normals.col(column) = cloud.normals.col(kept[i]);
  }
  return out;
}

}  // namespace r3pm
