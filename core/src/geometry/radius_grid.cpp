#include "r3pm/geometry/radius_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "r3pm/common/error.h"

namespace r3pm {

RadiusGrid::RadiusGrid(const Points& points, float radius) : radius_(radius), size_(points.cols()) {
  if (!(radius > 0.0f) || !std::isfinite(radius))
    throw Error(ErrorCode::kInvalidArgument,
                "RadiusGrid: radius must be positive and finite, got " + std::to_string(radius));
  if (points.cols() > std::numeric_limits<int32_t>::max())
    throw Error(ErrorCode::kInvalidArgument, "RadiusGrid: " + std::to_string(points.cols()) +
                                                 " points exceed the limit of 2^31 - 1");
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      throw Error(ErrorCode::kInvalidArgument,
                  "RadiusGrid: point " + std::to_string(i) + " has a non-finite coordinate");
  if (points.cols() == 0) return;

  // The grid covers every query that has a point within the radius.
  origin_ = points.rowwise().minCoeff().array() - radius;
  const Eigen::Vector3f extent = points.rowwise().maxCoeff().array() + radius - origin_.array();
  cell_ = radius / 2;
  const auto cells_at = [&](float cell) {
    int64_t total = 1;
    for (int a = 0; a < 3; ++a)
      total *= std::max<int64_t>(1, static_cast<int64_t>(std::ceil(extent[a] / cell)));
    return total;
  };
  while (cells_at(cell_) > kMaxCells) cell_ *= 1.25f;
  for (int a = 0; a < 3; ++a)
    dims_[static_cast<size_t>(a)] =
        std::max<int64_t>(1, static_cast<int64_t>(std::ceil(extent[a] / cell_)));
  const int64_t cells = dims_[0] * dims_[1] * dims_[2];

  // A point is a candidate of every cell whose centre lies within the radius
  // plus the half diagonal: any query in the cell within the radius of the
  // point is then that close to the centre. Counted first, then filled.
  half_diagonal_ = 0.5f * std::sqrt(3.0f) * cell_;
  const float reach = radius + half_diagonal_;
  const auto reach_cells = static_cast<int64_t>(std::ceil(reach / cell_));
  const float reach_squared = reach * reach;
  const auto for_each_cell = [&](const Eigen::Vector3f& p, auto&& visit) {
    std::array<int64_t, 3> lo{}, hi{};
    for (int a = 0; a < 3; ++a) {
      const auto c = static_cast<int64_t>(std::floor((p[a] - origin_[a]) / cell_));
      lo[static_cast<size_t>(a)] = std::max<int64_t>(0, c - reach_cells);
      hi[static_cast<size_t>(a)] = std::min(dims_[static_cast<size_t>(a)] - 1, c + reach_cells);
    }
    for (int64_t z = lo[2]; z <= hi[2]; ++z)
      for (int64_t y = lo[1]; y <= hi[1]; ++y)
        for (int64_t x = lo[0]; x <= hi[0]; ++x) {
          const Eigen::Vector3f centre =
              origin_ + cell_ * Eigen::Vector3f(static_cast<float>(x) + 0.5f,
                                                static_cast<float>(y) + 0.5f,
                                                static_cast<float>(z) + 0.5f);
          if (const float d = (centre - p).squaredNorm(); d <= reach_squared)
            visit((z * dims_[1] + y) * dims_[0] + x, std::sqrt(d));
        }
  };
  std::vector<uint32_t> count(static_cast<size_t>(cells) + 1, 0);
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    for_each_cell(points.col(i), [&](int64_t c, float) { ++count[static_cast<size_t>(c)]; });
  begin_.assign(static_cast<size_t>(cells) + 1, 0);
  uint64_t total = 0, listed = 0;
  for (int64_t c = 0; c < cells; ++c) {
    begin_[static_cast<size_t>(c)] = static_cast<uint32_t>(total);
    total += count[static_cast<size_t>(c)];
    listed += count[static_cast<size_t>(c)] > 0;
    if (total > kMaxEntries) break;
  }
  if (total > kMaxEntries || total > kMaxMeanList * listed)
    throw Error(ErrorCode::kInvalidArgument, "RadiusGrid: the radius " + std::to_string(radius) +
                                                 " is too wide for a grid over these " +
                                                 std::to_string(points.cols()) + " points (" +
                                                 std::to_string(total) + " candidates in " +
                                                 std::to_string(listed) + " cells)");
  begin_[static_cast<size_t>(cells)] = static_cast<uint32_t>(total);
  std::vector<std::pair<float, int32_t>> slots(total);
  std::vector<uint32_t> next(begin_.begin(), begin_.end() - 1);
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    for_each_cell(points.col(i), [&](int64_t c, float from_centre) {
      slots[next[static_cast<size_t>(c)]++] = {from_centre, static_cast<int32_t>(i)};
    });
  x_.resize(total), y_.resize(total), z_.resize(total), from_centre_.resize(total);
  index_.resize(total);
  for (int64_t c = 0; c < cells; ++c) {
    const auto first = slots.begin() + begin_[static_cast<size_t>(c)];
    const auto last = slots.begin() + begin_[static_cast<size_t>(c) + 1];
    std::sort(first, last);  // nearest the centre first; ties by index, so the order is fixed
  }
  for (size_t s = 0; s < total; ++s) {
    const auto [from_centre, i] = slots[s];
    x_[s] = points(0, i), y_[s] = points(1, i), z_[s] = points(2, i);
    from_centre_[s] = from_centre;
    index_[s] = i;
  }
}

Neighbor RadiusGrid::NearestWithin(const Eigen::Vector3f& query) const {
  if (!query.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "RadiusGrid: query point has a non-finite coordinate");
  Neighbor none{-1, std::numeric_limits<float>::infinity()};
  if (size_ == 0) return none;
  int64_t cell = 0, stride = 1;
  for (int a = 0; a < 3; ++a) {
    const float u = (query[a] - origin_[a]) / cell_;
    if (!(u >= 0.0f) || u >= static_cast<float>(dims_[static_cast<size_t>(a)])) return none;
    cell += static_cast<int64_t>(u) * stride;
    stride *= dims_[static_cast<size_t>(a)];
  }
  const uint32_t begin = begin_[static_cast<size_t>(cell)],
                 end = begin_[static_cast<size_t>(cell) + 1];
  const float qx = query.x(), qy = query.y(), qz = query.z();
  float best = radius_ * radius_;
  // A candidate lies at least its distance from the centre minus the half
  // diagonal from the query: past this bound no later one can be nearer.
  float stop = radius_ + half_diagonal_;
  int32_t best_slot = -1;
  for (uint32_t s = begin; s < end && from_centre_[s] <= stop; ++s) {
    const float dx = x_[s] - qx, dy = y_[s] - qy, dz = z_[s] - qz;
    const float d = dx * dx + dy * dy + dz * dz;
    if (d <= best) {
      best = d;
      best_slot = static_cast<int32_t>(s);
      stop = std::sqrt(d) + half_diagonal_;
    }
  }
  if (best_slot < 0) return none;
  return {index_[static_cast<size_t>(best_slot)], best};
}

}  // namespace r3pm
