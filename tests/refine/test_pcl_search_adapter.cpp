// KdTreeSearch, the adapter that answers PCL registration's neighbour queries with
// our own KD-tree, against PCL's FLANN-backed search on the same clouds.

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "pcl_search_adapter.h"

namespace r3pm {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr RandomCloud(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (size_t i = 0; i < n; ++i) cloud->push_back(pcl::PointXYZ(u(rng), u(rng), 0.3f * u(rng)));
  return cloud;
}

// Same neighbours as FLANN's exact search: equal squared distances, closest first,
// and equal indices (random floats leave no ties).
void ExpectSameAnswers(const pcl::search::Search<pcl::PointXYZ>& ours,
                       const pcl::search::Search<pcl::PointXYZ>& flann, int k) {
  const auto queries = RandomCloud(100, 99);
  for (const pcl::PointXYZ& q : *queries) {
    pcl::Indices a, b;
    std::vector<float> da, db;
    ASSERT_EQ(ours.nearestKSearch(q, k, a, da), flann.nearestKSearch(q, k, b, db));
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i], b[i]) << "k=" << k << " rank " << i;
      EXPECT_NEAR(da[i], db[i], 1e-6f);
      if (i > 0) {
        EXPECT_LE(da[i - 1], da[i]);
      }
    }
  }
}

TEST(KdTreeSearch, AnswersAsFlannDoes) {
  const auto cloud = RandomCloud(3000, 1);
  KdTreeSearch ours;
  pcl::search::KdTree<pcl::PointXYZ> flann;
  ours.setInputCloud(cloud);
  flann.setInputCloud(cloud);
  EXPECT_EQ(ours.getInputCloud(), cloud);
  for (int k : {1, 7, 20}) ExpectSameAnswers(ours, flann, k);
}

TEST(KdTreeSearch, ReturnsCloudIndicesOfASubset) {
  const auto cloud = RandomCloud(2000, 2);
  auto subset = std::make_shared<pcl::Indices>();
  for (int i = 1; i < 2000; i += 3) subset->push_back(i);
  KdTreeSearch ours;
  pcl::search::KdTree<pcl::PointXYZ> flann;
  ours.setInputCloud(cloud, subset);
  flann.setInputCloud(cloud, subset);
  for (int k : {1, 5}) ExpectSameAnswers(ours, flann, k);
}

TEST(KdTreeSearch, FewerPointsThanAskedForGivesAll) {
  const auto cloud = RandomCloud(4, 3);
  KdTreeSearch ours;
  ours.setInputCloud(cloud);
  pcl::Indices indices;
  std::vector<float> distances;
  EXPECT_EQ(ours.nearestKSearch(pcl::PointXYZ(0, 0, 0), 10, indices, distances), 4);
  EXPECT_EQ(indices.size(), 4u);
  // PCL's index-based overload reaches our point query.
  EXPECT_EQ(ours.nearestKSearch(*cloud, 2, 1, indices, distances), 1);
  EXPECT_EQ(indices[0], 2);
  EXPECT_FLOAT_EQ(distances[0], 0.0f);
}

TEST(KdTreeSearch, RefusesRadiusSearchAndBadQueries) {
  KdTreeSearch ours;
  ours.setInputCloud(RandomCloud(50, 4));
  pcl::Indices indices;
  std::vector<float> distances;
  EXPECT_THROW(ours.radiusSearch(pcl::PointXYZ(0, 0, 0), 0.5, indices, distances, 0), Error);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(ours.nearestKSearch(pcl::PointXYZ(nan, 0, 0), 1, indices, distances), Error);
}

// The bounded view answers as the shared tree within its radius, and "none"
// (index 0, infinitely far: PCL drops the pair by its distance) beyond it.
TEST(BoundedKdTreeSearch, AnswersAsTheSharedTreeWithinTheRadiusAndNoneBeyond) {
  const auto cloud = RandomCloud(3000, 5);
  auto shared = std::make_shared<KdTreeSearch>();
  shared->setInputCloud(cloud);
  const float radius = 0.08f;
  const BoundedKdTreeSearch bounded(shared, radius);
  EXPECT_EQ(bounded.getInputCloud(), cloud);
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  int inside = 0, outside = 0;
  for (int i = 0; i < 400; ++i) {
    const pcl::PointXYZ q(u(rng), u(rng), u(rng));
    pcl::Indices a, b;
    std::vector<float> da, db;
    ASSERT_EQ(bounded.nearestKSearch(q, 1, a, da), 1);
    ASSERT_EQ(shared->nearestKSearch(q, 1, b, db), 1);
    if (db[0] <= radius * radius) {
      ++inside;
      EXPECT_EQ(a[0], b[0]);
      EXPECT_EQ(da[0], db[0]);
    } else {
      ++outside;
      EXPECT_EQ(a[0], 0);
      EXPECT_EQ(da[0], std::numeric_limits<float>::infinity());
    }
  }
  EXPECT_GT(inside, 0);
  EXPECT_GT(outside, 0);
  // k > 1 (no registration asks it of the target) is answered in full.
  pcl::Indices indices;
  std::vector<float> distances;
  EXPECT_EQ(bounded.nearestKSearch(pcl::PointXYZ(5, 5, 5), 3, indices, distances), 3);
  BoundedKdTreeSearch rebuilt(shared, radius);
  EXPECT_THROW(rebuilt.setInputCloud(cloud), Error);
}

}  // namespace
}  // namespace r3pm
