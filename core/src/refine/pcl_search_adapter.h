#pragma once
// PCL's registration classes search through pcl::search::KdTree, whose Debian
// FLANN opens an OpenMP parallel region for every single query: with GICP's
// thousands of one-point queries per request that bookkeeping cost more than the
// searches (r3pm-micro gicp). This adapter keeps PCL's algorithms and answers
// their queries with our own KD-tree (exact, immutable, thread-safe to query).
// Included only by pcl_registration.cpp, the one translation unit that sees PCL.

#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

// What both adapters share: PCL's interface, cloud indices of the tree's
// points (the whole cloud, or the subset PCL names), and no radius search:
// neither GICP nor ICP asks for one, so it is refused rather than answered
// approximately.
class TreeBackedSearch : public pcl::search::KdTree<pcl::PointXYZ> {
 public:
  using Base = pcl::search::KdTree<pcl::PointXYZ>;
  using Base::radiusSearch;

  int radiusSearch(const pcl::PointXYZ&, double, pcl::Indices&, std::vector<float>&,
                   unsigned int) const override {
    throw Error(ErrorCode::kInternal, std::string(name_) + ": radius search is not provided");
  }

 protected:
  explicit TreeBackedSearch(const char* name) : name_(name) {}

  pcl::index_t CloudIndex(Eigen::Index tree_index) const {
    const bool subset = indices_ != nullptr && !indices_->empty();
    return subset ? (*indices_)[static_cast<size_t>(tree_index)]
                  : static_cast<pcl::index_t>(tree_index);
  }

 private:
  const char* name_;
};

class KdTreeSearch final : public TreeBackedSearch {
 public:
  using Base::nearestKSearch;  // PCL's index-based overloads forward to ours

  KdTreeSearch() : TreeBackedSearch("KdTreeSearch") {}
  const r3pm::KdTree& tree() const { return tree_points_; }

  // Builds our tree only (not FLANN's): PCL calls this for the source cloud of every
  // request, and once for a CAD model's target.
  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override {
    input_ = cloud;
    indices_ = indices;
    const bool subset = indices != nullptr && !indices->empty();
    const size_t n = subset ? indices->size() : cloud->size();
    Points points(3, static_cast<Eigen::Index>(n));
    for (size_t i = 0; i < n; ++i) {
      const pcl::PointXYZ& p = (*cloud)[subset ? static_cast<size_t>((*indices)[i]) : i];
      points.col(static_cast<Eigen::Index>(i)) = Eigen::Vector3f(p.x, p.y, p.z);
    }
    tree_points_ = r3pm::KdTree(std::move(points));
  }

  int nearestKSearch(const pcl::PointXYZ& point, int k, pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override {
    const Eigen::Vector3f query(point.x, point.y, point.z);
    if (k == 1) {  // GICP's correspondence search: no allocation
      const Neighbor n = tree_points_.Nearest(query);
      k_indices.assign(1, CloudIndex(n.index));
      k_sqr_distances.assign(1, n.squared_distance);
      return 1;
    }
    const std::vector<Neighbor> found = tree_points_.KNearest(query, k);
    k_indices.resize(found.size());
    k_sqr_distances.resize(found.size());
    for (size_t i = 0; i < found.size(); ++i) {
      k_indices[i] = CloudIndex(found[i].index);
      k_sqr_distances[i] = found[i].squared_distance;
    }
    return static_cast<int>(found.size());
  }

 private:
  r3pm::KdTree tree_points_;
};

// One registration's view of a shared target tree: the nearest neighbour of each
// correspondence query is looked for within the correspondence distance only.
// GICP and ICP drop a pair beyond it whatever its distance, so a query that has
// none within it is answered "none" (infinitely far) after one descent, where an
// unbounded search of a point far off the part visits much of the tree. Built
// per call around the shared tree (no copy); never given a cloud of its own.
class BoundedKdTreeSearch final : public TreeBackedSearch {
 public:
  using Base::nearestKSearch;

  BoundedKdTreeSearch(std::shared_ptr<const KdTreeSearch> target, float radius)
      : TreeBackedSearch("BoundedKdTreeSearch"), target_(std::move(target)), radius_(radius) {
    input_ = target_->getInputCloud();
    indices_ = target_->getIndices();
  }

  void setInputCloud(const PointCloudConstPtr&,
                     const IndicesConstPtr& = IndicesConstPtr()) override {
    throw Error(ErrorCode::kInternal,
                "BoundedKdTreeSearch: the shared target tree is never rebuilt");
  }

  int nearestKSearch(const pcl::PointXYZ& point, int k, pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override {
    if (k != 1) return target_->nearestKSearch(point, k, k_indices, k_sqr_distances);
    const Neighbor n =
        target_->tree().NearestWithin(Eigen::Vector3f(point.x, point.y, point.z), radius_);
    // PCL reads an answer for every query; beyond the radius it is dropped by its distance.
    k_indices.assign(1, n.index < 0 ? 0 : CloudIndex(n.index));
    k_sqr_distances.assign(1, n.squared_distance);
    return 1;
  }

 private:
  std::shared_ptr<const KdTreeSearch> target_;
  float radius_;
};

}  // namespace r3pm
