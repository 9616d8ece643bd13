#pragma once
// A static 3-D KD-tree for nearest-neighbour queries (metrics, correspondence
// checks). Built once, immutable, safe to query from many threads.
//
// Median split on the widest axis of each node's points, leaf buckets of at most
// 16 points, nodes in one flat array. Queries are exact (up to float rounding
// of the pruning bound): ties between equidistant points may return any of them.
// Errors: building on a non-finite point or on more than INT32_MAX points throws
// kInvalidArgument; querying an empty tree throws kFailedPrecondition; a
// non-finite query, k <= 0 or a negative or non-finite radius throws kInvalidArgument.

#include <array>
#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

struct Neighbor {
  Eigen::Index index = -1;
  float squared_distance = 0.0f;
};

class KdTree {
 public:
  KdTree() = default;
  explicit KdTree(Points points);

  Neighbor Nearest(const Eigen::Vector3f& query) const;
  // The nearest of the points within `radius` (squared distance <= radius^2), or
  // index -1 at infinite distance when there is none. Cheaper than Nearest for a query far from
  // every point: the radius prunes from the start (ICP correspondences beyond their distance are
  // dropped anyway).
  Neighbor NearestWithin(const Eigen::Vector3f& query, float radius) const;
  // The k nearest, closest first (fewer if the tree holds fewer).
  std::vector<Neighbor> KNearest(const Eigen::Vector3f& query, int k) const;
  // The k nearest of those within `radius` (squared distance <= radius^2), closest
  // first: KNearest(k) cut at the radius, found without a k-heap.
  std::vector<Neighbor> KNearestWithin(const Eigen::Vector3f& query, int k, float radius) const;
  // Whether any point lies within `radius` (squared distance <= radius^2): the
  // search ends at the first one found, so it is cheaper than KNearestWithin(1)
  // when only the count of covered queries matters (fitness).
  bool AnyWithin(const Eigen::Vector3f& query, float radius) const;
  // Nearest neighbour of every column of `queries`, split over `threads`.
  std::vector<Neighbor> NearestAll(const Points& queries, int threads = 1) const;

  const Points& points() const { return points_; }
  Eigen::Index size() const { return points_.cols(); }

 private:
  // Inner node: children at `left` and `right`, split on `axis` at `split`.
  // Leaf (axis < 0): points [begin, end) of `bucket_points_` / `order_`.
  struct Node {
    float split = 0.0f;
    int32_t axis = -1;
    int32_t left_or_begin = 0;
    int32_t right_or_end = 0;
  };
  class Builder;
  class NearestSearch;
  class KNearestSearch;
  class RadiusSearch;
  class AnyWithinSearch;

  void CheckQuery(const Eigen::Vector3f& query) const;
  // The depth-first descent all searches share (defined in kdtree.cpp).
  template <typename Leaf, typename VisitFar>
  void Descend(int32_t node_index, float cell_distance, std::array<float, 3>& offset,
               const Eigen::Vector3f& query, Leaf& leaf, VisitFar& visit_far) const;

  Points points_;
  std::vector<Eigen::Index> order_;  // point indices, permuted into leaf buckets
  // points_ permuted by `order_`, N x 3 column-major: a leaf's x, y and z each
  // lie contiguous, so its distances vectorize.
  Eigen::Matrix<float, Eigen::Dynamic, 3> bucket_points_;
  std::vector<Node> nodes_;
};

}  // namespace r3pm
