#pragma once
// Nearest neighbour within one fixed radius, by a uniform grid over a fixed
// cloud: each cell lists every point that can lie within the radius of a query
// inside it (those within the radius plus the cell's half diagonal of its
// centre), nearest the centre first, so a query reads the start of one list
// and stops at the first candidate farther from the centre than its best
// distance so far plus the half diagonal. For the correspondences of GICP,
// asked of one CAD sample at one distance thousands of times per request,
// where a KD-tree's descent costs more than the distances (docs/TUNING.md,
// "GICP correspondences from a radius grid").
//
// Exact as KdTree::NearestWithin (ties between equidistant points may return
// either). Cells are radius / 2 wide, wider when the cloud would need more
// than kMaxCells of them. Errors: a non-finite point, more than INT32_MAX
// points, or a radius that is not positive and finite throw kInvalidArgument,
// and so does a radius so wide against the cloud's spacing that a list would
// hold more than kMaxMeanList candidates on average (a query would read them
// all: the tree is faster there) or all of them more than kMaxEntries; a
// non-finite query throws kInvalidArgument.

#include <array>
#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

class RadiusGrid {
 public:
  RadiusGrid() = default;
  RadiusGrid(const Points& points, float radius);

  // The nearest point within radius() (squared distance <= radius^2), or index
  // -1 at infinite distance when there is none; an empty grid has none.
  Neighbor NearestWithin(const Eigen::Vector3f& query) const;

  float radius() const { return radius_; }
  Eigen::Index size() const { return size_; }
  // Candidates over all cells: what the grid costs in memory, 20 bytes each.
  size_t entries() const { return index_.size(); }

  static constexpr int64_t kMaxCells = int64_t{1} << 22;
  static constexpr uint64_t kMaxEntries = uint64_t{1} << 24;  // 320 MB
  static constexpr uint64_t kMaxMeanList = 512;

 private:
  float radius_ = 0, cell_ = 0, half_diagonal_ = 0;
  Eigen::Index size_ = 0;
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  std::array<int64_t, 3> dims_{0, 0, 0};
  std::vector<uint32_t> begin_;  // per cell (x fastest), then one past the last
  // The candidates of all cells, cell by cell: coordinates apart so that a
  // cell's distances vectorize.
  std::vector<float> x_, y_, z_;
  std::vector<float> from_centre_;  // each candidate's distance from its cell's centre
  std::vector<int32_t> index_;
};

}  // namespace r3pm
