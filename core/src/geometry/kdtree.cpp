#include "r3pm/geometry/kdtree.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"

namespace r3pm {
namespace {

// 8..16 points per leaf: small enough to prune well, big enough that the scan
// (contiguous, branch-free) costs less than descending further.
constexpr int32_t kLeafSize = 16;

// Squared distances from q to the bucket slots [begin, end) (at most
// kLeafSize), read from the x, y, z columns: a loop the compiler vectorizes.
inline void LeafDistances(const float* x, const float* y, const float* z, int32_t begin,
                          int32_t end, const Eigen::Vector3f& q, float* out) {
  const float qx = q.x(), qy = q.y(), qz = q.z();
  for (int32_t i = begin; i < end; ++i) {
    const float dx = x[i] - qx;
    const float dy = y[i] - qy;
    const float dz = z[i] - qz;
    out[i - begin] = dx * dx + dy * dy + dz * dz;
  }
}

}  // namespace

// Depth-first descent: the near child first, the far child only when
// visit_far(its cell's squared distance) says it can still hold an answer. That
// distance is kept incrementally from the query to the node's cell (Arya & Mount),
// which is tighter than the distance to the splitting plane alone. `leaf` gets
// each visited leaf's squared distances and its first bucket slot.
template <typename Leaf, typename VisitFar>
void KdTree::Descend(int32_t node_index, float cell_distance, std::array<float, 3>& offset,
                     const Eigen::Vector3f& query, Leaf& leaf, VisitFar& visit_far) const {
  const Node& node = nodes_[static_cast<size_t>(node_index)];
  if (node.axis < 0) {
    float d[kLeafSize];
    LeafDistances(bucket_points_.col(0).data(), bucket_points_.col(1).data(),
                  bucket_points_.col(2).data(), node.left_or_begin, node.right_or_end, query, d);
    leaf(d, node.left_or_begin, node.right_or_end - node.left_or_begin);
    return;
  }
  const float diff = query[node.axis] - node.split;
  const int32_t near_child = diff < 0.0f ? node.left_or_begin : node.right_or_end;
  const int32_t far_child = diff < 0.0f ? node.right_or_end : node.left_or_begin;
  Descend(near_child, cell_distance, offset, query, leaf, visit_far);
  float& axis_offset = offset[static_cast<size_t>(node.axis)];
  const float old_offset = axis_offset;
  const float far_distance = cell_distance - old_offset * old_offset + diff * diff;
  if (visit_far(far_distance)) {
    axis_offset = diff;
    Descend(far_child, far_distance, offset, query, leaf, visit_far);
    axis_offset = old_offset;
  }
}

// Exact single-nearest search: a far cell is visited while it is closer than the best so far.
// With a bound, only points closer than it count, and a cell beyond it is never
// entered: a query far from every point ends after one descent.
class KdTree::NearestSearch {
 public:
  NearestSearch(const KdTree& tree, const Eigen::Vector3f& query)
      : tree_(tree), query_(query), best_slot_(0) {}
  NearestSearch(const KdTree& tree, const Eigen::Vector3f& query, float squared_bound)
      : tree_(tree), query_(query), best_(squared_bound) {}

  // Index -1 (at infinite distance) when a bound was given and no point lies within it.
  Neighbor Run() {
    Visit();
    if (best_slot_ < 0) return {-1, std::numeric_limits<float>::infinity()};
    return {tree_.order_[static_cast<size_t>(best_slot_)], best_};
  }

 private:
  void Visit() {
    std::array<float, 3> offset = {0.0f, 0.0f, 0.0f};
    // Reads only the `count` distances the leaf wrote (ties: the first kept).
    auto leaf = [this](const float* d, int32_t begin, int32_t count) {
      for (int32_t i = 0; i < count; ++i) {
        if (d[i] < best_) {
          best_ = d[i];
          best_slot_ = begin + i;
        }
      }
    };
    auto visit_far = [this](float cell_distance) { return cell_distance < best_; };
    tree_.Descend(0, 0.0f, offset, query_, leaf, visit_far);
  }

  const KdTree& tree_;
  const Eigen::Vector3f query_;
  float best_ = std::numeric_limits<float>::infinity();
  int32_t best_slot_ = -1;
};

// Exact k-nearest search: a bounded max-heap of the best k so far; its top is
// the pruning radius once it is full.
class KdTree::KNearestSearch {
 public:
  KNearestSearch(const KdTree& tree, const Eigen::Vector3f& query, size_t k)
      : tree_(tree), query_(query), k_(k) {
    heap_.reserve(k);
  }

  std::vector<Neighbor> Run() {
    Visit();
    std::sort_heap(heap_.begin(), heap_.end(), Closer);
    std::vector<Neighbor> result;
    result.reserve(heap_.size());
    for (const Candidate& c : heap_)
      result.push_back({tree_.order_[static_cast<size_t>(c.slot)], c.squared_distance});
    return result;
  }

 private:
  struct Candidate {
    float squared_distance;
    int32_t slot;
  };
  static bool Closer(const Candidate& a, const Candidate& b) {
    return a.squared_distance < b.squared_distance ||
           (a.squared_distance == b.squared_distance && a.slot < b.slot);
  }
  float Radius() const {
    return heap_.size() < k_ ? std::numeric_limits<float>::infinity()
                             : heap_.front().squared_distance;
  }

  void Visit() {
    std::array<float, 3> offset = {0.0f, 0.0f, 0.0f};
    auto leaf = [this](const float* d, int32_t begin, int32_t count) {
      for (int32_t i = 0; i < count; ++i) {
        const Candidate c = {d[i], begin + i};
        if (heap_.size() < k_) {
          heap_.push_back(c);
          std::push_heap(heap_.begin(), heap_.end(), Closer);
        } else if (c.squared_distance < heap_.front().squared_distance) {
          std::pop_heap(heap_.begin(), heap_.end(), Closer);
          heap_.back() = c;
          std::push_heap(heap_.begin(), heap_.end(), Closer);
        }
      }
    };
    auto visit_far = [this](float cell_distance) { return cell_distance < Radius(); };
    tree_.Descend(0, 0.0f, offset, query_, leaf, visit_far);
  }

  const KdTree& tree_;
  const Eigen::Vector3f query_;
  const size_t k_;
  std::vector<Candidate> heap_;
};

// Exact fixed-radius search: every point within the radius, then the closest k of
// them in KNearest's order. The radius prunes from the start, so a small ball in a
// dense cloud costs a few leaves instead of growing a k-heap across them.
class KdTree::RadiusSearch {
 public:
  RadiusSearch(const KdTree& tree, const Eigen::Vector3f& query, float squared_radius)
      : tree_(tree), query_(query), squared_radius_(squared_radius) {}

  std::vector<Neighbor> Run(size_t k) {
    Visit();
    auto closer = [](const Neighbor& a, const Neighbor& b) {  // (distance, slot), as KNearest
      return a.squared_distance < b.squared_distance ||
             (a.squared_distance == b.squared_distance && a.index < b.index);
    };
    if (found_.size() > k) {
      std::nth_element(found_.begin(), found_.begin() + static_cast<std::ptrdiff_t>(k),
                       found_.end(), closer);
      found_.resize(k);
    }
    std::sort(found_.begin(), found_.end(), closer);
    for (Neighbor& n : found_) n.index = tree_.order_[static_cast<size_t>(n.index)];
    return std::move(found_);
  }

 private:
  void Visit() {
    std::array<float, 3> offset = {0.0f, 0.0f, 0.0f};
    auto leaf = [this](const float* d, int32_t begin, int32_t count) {
      for (int32_t i = 0; i < count; ++i)
        if (d[i] <= squared_radius_) found_.push_back({begin + i, d[i]});  // slot for now
    };
    auto visit_far = [this](float cell_distance) { return cell_distance <= squared_radius_; };
    tree_.Descend(0, 0.0f, offset, query_, leaf, visit_far);
  }

  const KdTree& tree_;
  const Eigen::Vector3f query_;
  const float squared_radius_;
  std::vector<Neighbor> found_;
};

// Existence within a radius: once a point is found no far cell is visited, so
// the search is one descent to the query's leaf for most queries on a surface.
class KdTree::AnyWithinSearch {
 public:
  AnyWithinSearch(const KdTree& tree, const Eigen::Vector3f& query, float squared_radius)
      : tree_(tree), query_(query), squared_radius_(squared_radius) {}

  bool Run() {
    std::array<float, 3> offset = {0.0f, 0.0f, 0.0f};
    auto leaf = [this](const float* d, int32_t, int32_t count) {
      for (int32_t i = 0; i < count && !found_; ++i) found_ = d[i] <= squared_radius_;
    };
    auto visit_far = [this](float cell_distance) {
      return !found_ && cell_distance <= squared_radius_;
    };
    tree_.Descend(0, 0.0f, offset, query_, leaf, visit_far);
    return found_;
  }

 private:
  const KdTree& tree_;
  const Eigen::Vector3f query_;
  const float squared_radius_;
  bool found_ = false;
};

// Builds the node array over a contiguous copy of the points (coordinates and
// original index together), so partitioning never chases indices into points_.
class KdTree::Builder {
 public:
  explicit Builder(const Points& points) : items_(static_cast<size_t>(points.cols())) {
    for (Eigen::Index i = 0; i < points.cols(); ++i)
      items_[static_cast<size_t>(i)] = {{points(0, i), points(1, i), points(2, i)},
                                        static_cast<int32_t>(i)};
  }

  void Run(KdTree& tree) {
    const auto n = static_cast<int32_t>(items_.size());
    // Leaves hold more than kLeafSize / 2 points, so there are < 4n / kLeafSize nodes.
    nodes_.reserve(4 * static_cast<size_t>(n) / kLeafSize + 1);
    Build(0, n);
    tree.nodes_ = std::move(nodes_);
    tree.order_.resize(items_.size());
    tree.bucket_points_.resize(n, 3);
    for (int32_t i = 0; i < n; ++i) {
      const Item& item = items_[static_cast<size_t>(i)];
      tree.order_[static_cast<size_t>(i)] = item.index;
      tree.bucket_points_.row(i) << item.p[0], item.p[1], item.p[2];
    }
  }

 private:
  struct Item {
    float p[3];
    int32_t index;
  };

  int32_t Build(int32_t begin, int32_t end) {
    const auto index = static_cast<int32_t>(nodes_.size());
    nodes_.emplace_back();
    if (end - begin <= kLeafSize) {
      nodes_.back() = {0.0f, -1, begin, end};
      return index;
    }
    const auto first = items_.begin() + begin;
    const auto last = items_.begin() + end;
    float lo[3] = {first->p[0], first->p[1], first->p[2]};
    float hi[3] = {lo[0], lo[1], lo[2]};
    for (auto it = first + 1; it != last; ++it)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], it->p[a]);
        hi[a] = std::max(hi[a], it->p[a]);
      }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;

    // Median split: everything before `mid` is <= split, everything from it on
    // is >=, which is all the search's pruning bound needs (duplicates may
    // straddle the plane).
    int32_t mid = 0;
    float split = 0.0f;
    if (!SplitAtSampledMedian(begin, end, axis, mid, split)) {
      mid = begin + (end - begin) / 2;
      std::nth_element(first, items_.begin() + mid, last,
                       [axis](const Item& a, const Item& b) { return a.p[axis] < b.p[axis]; });
      split = items_[static_cast<size_t>(mid)].p[axis];
    }

    Build(begin, mid);  // the left child is always index + 1
    const int32_t right = Build(mid, end);
    nodes_[static_cast<size_t>(index)] = {split, axis, index + 1, right};
    return index;
  }

  // On big nodes an exact median (introselect, several passes) costs more than
  // it buys: one partition around the median of 31 evenly spaced items is close
  // to balanced and took the 100k-point build from ~28 to ~21 ms here. Falls
  // back (returns false) on small nodes, so leaves still hold 8..16 points, and
  // when the split is worse than 1:3 (e.g. many duplicates of the pivot).
  bool SplitAtSampledMedian(int32_t begin, int32_t end, int axis, int32_t& mid, float& split) {
    constexpr int32_t kSample = 31;
    const int32_t count = end - begin;
    if (count < 8 * kLeafSize) return false;
    std::array<float, kSample> sample;
    for (int32_t s = 0; s < kSample; ++s)
      sample[static_cast<size_t>(s)] =
          items_[static_cast<size_t>(begin + (2 * s + 1) * (count / (2 * kSample)))].p[axis];
    std::nth_element(sample.begin(), sample.begin() + kSample / 2, sample.end());
    const float pivot = sample[kSample / 2];
    const auto boundary =
        std::partition(items_.begin() + begin, items_.begin() + end,
                       [axis, pivot](const Item& item) { return item.p[axis] < pivot; });
    const auto left = static_cast<int32_t>(boundary - items_.begin()) - begin;
    if (left < count / 4 || left > count - count / 4) return false;
    mid = begin + left;
    split = pivot;
    return true;
  }

  std::vector<Item> items_;
  std::vector<Node> nodes_;
};

KdTree::KdTree(Points points) : points_(std::move(points)) {
  const Eigen::Index n = points_.cols();
  if (n > std::numeric_limits<int32_t>::max())
    throw Error(ErrorCode::kInvalidArgument,
                "KdTree: " + std::to_string(n) + " points exceed the limit of 2^31 - 1");
  if (!points_.allFinite())
    for (Eigen::Index i = 0; i < n; ++i)
      if (!points_.col(i).allFinite())
        throw Error(ErrorCode::kInvalidArgument,
                    "KdTree: point " + std::to_string(i) + " has a non-finite coordinate");
  if (n == 0) return;
  Builder(points_).Run(*this);
}

void KdTree::CheckQuery(const Eigen::Vector3f& query) const {
  if (nodes_.empty())
    throw Error(ErrorCode::kFailedPrecondition,
                "KdTree: query on an empty tree (built on 0 points)");
  if (!query.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "KdTree: query point has a non-finite coordinate");
}

Neighbor KdTree::Nearest(const Eigen::Vector3f& query) const {
  CheckQuery(query);
  return NearestSearch(*this, query).Run();
}

Neighbor KdTree::NearestWithin(const Eigen::Vector3f& query, float radius) const {
  if (!(radius >= 0.0f) || !std::isfinite(radius))
    throw Error(
        ErrorCode::kInvalidArgument,
        "KdTree::NearestWithin: radius must be finite and >= 0, got " + std::to_string(radius));
  CheckQuery(query);
  // The search keeps points strictly closer than its bound: one ulp past r^2
  // keeps those at exactly r.
  const float bound = std::nextafter(radius * radius, std::numeric_limits<float>::infinity());
  return NearestSearch(*this, query, bound).Run();
}

std::vector<Neighbor> KdTree::KNearest(const Eigen::Vector3f& query, int k) const {
  if (k <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "KdTree::KNearest: k must be positive, got " + std::to_string(k));
  CheckQuery(query);
  const auto count = static_cast<size_t>(std::min<Eigen::Index>(k, size()));
  return KNearestSearch(*this, query, count).Run();
}

std::vector<Neighbor> KdTree::KNearestWithin(const Eigen::Vector3f& query, int k,
                                             float radius) const {
  if (k <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "KdTree::KNearestWithin: k must be positive, got " + std::to_string(k));
  if (!(radius >= 0.0f) || !std::isfinite(radius))
    throw Error(
        ErrorCode::kInvalidArgument,
        "KdTree::KNearestWithin: radius must be finite and >= 0, got " + std::to_string(radius));
  CheckQuery(query);
  return RadiusSearch(*this, query, radius * radius).Run(static_cast<size_t>(k));
}

bool KdTree::AnyWithin(const Eigen::Vector3f& query, float radius) const {
  if (!(radius >= 0.0f) || !std::isfinite(radius))
    throw Error(ErrorCode::kInvalidArgument,
                "KdTree::AnyWithin: radius must be finite and >= 0, got " + std::to_string(radius));
  CheckQuery(query);
  return AnyWithinSearch(*this, query, radius * radius).Run();
}

std::vector<Neighbor> KdTree::NearestAll(const Points& queries, int threads) const {
  if (nodes_.empty())
    throw Error(ErrorCode::kFailedPrecondition,
                "KdTree::NearestAll: query on an empty tree (built on 0 points)");
  std::vector<Neighbor> result(static_cast<size_t>(queries.cols()));
  ParallelFor(queries.cols(), threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      const Eigen::Vector3f q = queries.col(i);
      if (!q.allFinite())
        throw Error(ErrorCode::kInvalidArgument, "KdTree::NearestAll: query column " +
                                                     std::to_string(i) +
                                                     " has a non-finite coordinate");
      result[static_cast<size_t>(i)] = NearestSearch(*this, q).Run();
    }
  });
  return result;
}

}  // namespace r3pm
