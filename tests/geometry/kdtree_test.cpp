#include "r3pm/geometry/kdtree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"

namespace r3pm {
namespace {

Points RandomCloud(Eigen::Index n, uint64_t seed, double extent = 1.0) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(a, i) = static_cast<float>(rng.Uniform(-extent, extent));
  return p;
}

// Points on a coarse integer lattice: many exact duplicates and equidistant ties.
Points LatticeCloud(Eigen::Index n, uint64_t seed) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(a, i) = static_cast<float>(rng.UniformInt(0, 3));
  return p;
}

std::vector<float> BruteForceSquaredDistances(const Points& points, const Eigen::Vector3f& q) {
  std::vector<float> d(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    d[static_cast<size_t>(i)] = (points.col(i) - q).squaredNorm();
  return d;
}

float TrueSquaredDistance(const Points& points, Eigen::Index i, const Eigen::Vector3f& q) {
  return (points.col(i) - q).squaredNorm();
}

void ExpectNearestMatchesBruteForce(const Points& points, const Points& queries) {
  const KdTree tree(points);
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    const Eigen::Vector3f q = queries.col(j);
    const std::vector<float> d = BruteForceSquaredDistances(points, q);
    const float best = *std::min_element(d.begin(), d.end());
    const Neighbor n = tree.Nearest(q);
    ASSERT_GE(n.index, 0);
    ASSERT_LT(n.index, points.cols());
    EXPECT_NEAR(n.squared_distance, best, 1e-6f * (1.0f + best)) << "query " << j;
    EXPECT_NEAR(TrueSquaredDistance(points, n.index, q), best, 1e-6f * (1.0f + best));
  }
}

TEST(KdTree, NearestMatchesBruteForceOnRandomCloud) {
  ExpectNearestMatchesBruteForce(RandomCloud(3000, 1), RandomCloud(500, 2, 1.3));
}

TEST(KdTree, NearestMatchesBruteForceWithDuplicatesAndTies) {
  ExpectNearestMatchesBruteForce(LatticeCloud(2000, 3), LatticeCloud(300, 4));
  // Queries halfway between lattice points are equidistant to several of them.
  Points half = LatticeCloud(300, 5);
  half.array() += 0.5f;
  ExpectNearestMatchesBruteForce(LatticeCloud(2000, 3), half);
}

TEST(KdTree, NearestOnAllIdenticalPointsReturnsThatPoint) {
  const Points points = Points::Constant(3, 1000, 2.5f);
  const KdTree tree(points);
  const Neighbor n = tree.Nearest(Eigen::Vector3f(2.5f, 2.5f, 3.5f));
  EXPECT_FLOAT_EQ(n.squared_distance, 1.0f);
  EXPECT_GE(n.index, 0);
  EXPECT_LT(n.index, 1000);
}

TEST(KdTree, SinglePointTree) {
  Points p(3, 1);
  p << 1.0f, 2.0f, 3.0f;
  const KdTree tree(p);
  const Neighbor n = tree.Nearest(Eigen::Vector3f::Zero());
  EXPECT_EQ(n.index, 0);
  EXPECT_FLOAT_EQ(n.squared_distance, 14.0f);
  const auto k = tree.KNearest(Eigen::Vector3f::Zero(), 5);
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0].index, 0);
}

void ExpectKNearestMatchesBruteForce(const Points& points, const Points& queries, int k) {
  const KdTree tree(points);
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    const Eigen::Vector3f q = queries.col(j);
    std::vector<float> d = BruteForceSquaredDistances(points, q);
    std::sort(d.begin(), d.end());
    const std::vector<Neighbor> got = tree.KNearest(q, k);
    const size_t expected = std::min<size_t>(static_cast<size_t>(k), d.size());
    ASSERT_EQ(got.size(), expected);
    std::vector<Eigen::Index> indices;
    for (size_t r = 0; r < got.size(); ++r) {
      EXPECT_NEAR(got[r].squared_distance, d[r], 1e-6f * (1.0f + d[r])) << "query " << j;
      EXPECT_NEAR(TrueSquaredDistance(points, got[r].index, q), d[r], 1e-6f * (1.0f + d[r]));
      if (r > 0) {
        EXPECT_LE(got[r - 1].squared_distance, got[r].squared_distance);
      }
      indices.push_back(got[r].index);
    }
    std::sort(indices.begin(), indices.end());
    EXPECT_EQ(std::adjacent_find(indices.begin(), indices.end()), indices.end())
        << "an index returned twice";
  }
}

TEST(KdTree, KNearestMatchesBruteForceOnRandomCloud) {
  ExpectKNearestMatchesBruteForce(RandomCloud(2000, 6), RandomCloud(200, 7, 1.2), 1);
  ExpectKNearestMatchesBruteForce(RandomCloud(2000, 6), RandomCloud(200, 7, 1.2), 10);
  ExpectKNearestMatchesBruteForce(RandomCloud(2000, 6), RandomCloud(50, 8, 1.2), 100);
}

TEST(KdTree, KNearestMatchesBruteForceWithDuplicatesAndTies) {
  ExpectKNearestMatchesBruteForce(LatticeCloud(1500, 9), LatticeCloud(100, 10), 20);
}

TEST(KdTree, KNearestReturnsWholeTreeWhenKExceedsSize) {
  ExpectKNearestMatchesBruteForce(RandomCloud(40, 11), RandomCloud(10, 12), 100);
}

// KNearestWithin is KNearest cut at the radius: the same points in the same order,
// also where a lattice makes many distances equal.
void ExpectKNearestWithinIsCutKNearest(const Points& points, const Points& queries, int k,
                                       float radius) {
  const KdTree tree(points);
  size_t cut_somewhere = 0;
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    std::vector<Neighbor> expected = tree.KNearest(queries.col(j), k);
    const size_t all = expected.size();
    expected.erase(
        std::find_if(expected.begin(), expected.end(),
                     [&](const Neighbor& n) { return n.squared_distance > radius * radius; }),
        expected.end());
    cut_somewhere += expected.size() < all;
    const std::vector<Neighbor> got = tree.KNearestWithin(queries.col(j), k, radius);
    ASSERT_EQ(got.size(), expected.size()) << "query " << j;
    for (size_t r = 0; r < got.size(); ++r) {
      EXPECT_FLOAT_EQ(got[r].squared_distance, expected[r].squared_distance)
          << "query " << j << " rank " << r;
      EXPECT_NEAR(TrueSquaredDistance(points, got[r].index, queries.col(j)),
                  got[r].squared_distance, 1e-6f);
    }
  }
  EXPECT_GT(cut_somewhere, 0u) << "the radius never cut: the test would not see a pruning error";
}

TEST(KdTree, KNearestWithinIsKNearestCutAtTheRadius) {
  ExpectKNearestWithinIsCutKNearest(RandomCloud(3000, 21), RandomCloud(200, 22, 1.2), 96, 0.2f);
  ExpectKNearestWithinIsCutKNearest(RandomCloud(3000, 21), RandomCloud(200, 22, 1.2), 8, 0.1f);
  ExpectKNearestWithinIsCutKNearest(LatticeCloud(1500, 9), LatticeCloud(100, 10), 30, 0.5f);
}

TEST(KdTree, KNearestWithinZeroRadiusFindsOnlyCoincidentPoints) {
  const Points points = RandomCloud(100, 23);
  const KdTree tree(points);
  const std::vector<Neighbor> got = tree.KNearestWithin(points.col(42), 5, 0.0f);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].index, 42);
}

TEST(KdTree, KNearestWithinRejectsBadArguments) {
  const KdTree tree(RandomCloud(10, 24));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(tree.KNearestWithin(Eigen::Vector3f::Zero(), 0, 0.5f), Error);
  EXPECT_THROW(tree.KNearestWithin(Eigen::Vector3f::Zero(), 3, -0.1f), Error);
  EXPECT_THROW(tree.KNearestWithin(Eigen::Vector3f::Zero(), 3, nan), Error);
  EXPECT_THROW(tree.KNearestWithin(Eigen::Vector3f(nan, 0, 0), 3, 0.5f), Error);
  EXPECT_THROW(KdTree().KNearestWithin(Eigen::Vector3f::Zero(), 3, 0.5f), Error);
}

TEST(KdTree, NearestAllMatchesNearestForAnyThreadCount) {
  const KdTree tree(RandomCloud(5000, 13));
  const Points queries = RandomCloud(2001, 14);
  const std::vector<Neighbor> one = tree.NearestAll(queries, 1);
  const std::vector<Neighbor> four = tree.NearestAll(queries, 4);
  ASSERT_EQ(one.size(), 2001u);
  ASSERT_EQ(four.size(), 2001u);
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    const Neighbor n = tree.Nearest(queries.col(j));
    EXPECT_EQ(one[static_cast<size_t>(j)].index, n.index);
    EXPECT_EQ(four[static_cast<size_t>(j)].index, n.index);
    EXPECT_EQ(four[static_cast<size_t>(j)].squared_distance, n.squared_distance);
  }
}

TEST(KdTree, NearestAllOfNoQueriesIsEmpty) {
  const KdTree tree(RandomCloud(10, 15));
  EXPECT_TRUE(tree.NearestAll(Points(3, 0), 2).empty());
}

// Lattice queries moved half a step along x (exactly at radius 0.5 of the
// lattice: counted as within) or along x and y (outside it).
Points HalfStepOffLattice() {
  Points moved = LatticeCloud(100, 10);
  for (Eigen::Index j = 0; j < moved.cols(); ++j)
    moved.col(j) += Eigen::Vector3f(0.5f, j % 2 ? 0.5f : 0.0f, 0.0f);
  return moved;
}

// AnyWithin answers exactly "is the nearest point within the radius", for
// queries on, near and far from the cloud, and at distances a lattice makes equal.
void ExpectAnyWithinIsNearestWithin(const Points& points, const Points& queries, float radius) {
  const KdTree tree(points);
  size_t inside = 0;
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    const bool expected = tree.Nearest(queries.col(j)).squared_distance <= radius * radius;
    inside += expected;
    EXPECT_EQ(tree.AnyWithin(queries.col(j), radius), expected) << "query " << j;
  }
  EXPECT_GT(inside, 0u) << "no query was covered: the test would not see a missed point";
  EXPECT_LT(inside, static_cast<size_t>(queries.cols()))
      << "every query was covered: the test would not see a false hit";
}

TEST(KdTree, AnyWithinIsTheNearestPointWithinTheRadius) {
  ExpectAnyWithinIsNearestWithin(RandomCloud(3000, 31), RandomCloud(400, 32, 1.5), 0.05f);
  ExpectAnyWithinIsNearestWithin(RandomCloud(3000, 31), RandomCloud(400, 32, 1.5), 0.2f);
  ExpectAnyWithinIsNearestWithin(LatticeCloud(1500, 9), HalfStepOffLattice(), 0.5f);
  // A query on a point is within radius 0 of it; one far off is within 1 of none.
  const Points points = RandomCloud(100, 33);
  const KdTree tree(points);
  EXPECT_TRUE(tree.AnyWithin(points.col(7), 0.0f));
  EXPECT_FALSE(tree.AnyWithin(Eigen::Vector3f(50, 50, 50), 1.0f));
}

// NearestWithin is Nearest cut at the radius: the same distance inside it
// (and the same point, ties aside), none beyond it.
void ExpectNearestWithinIsNearestCutAtTheRadius(const Points& points, const Points& queries,
                                                float radius) {
  const KdTree tree(points);
  size_t inside = 0;
  for (Eigen::Index j = 0; j < queries.cols(); ++j) {
    const Neighbor nearest = tree.Nearest(queries.col(j));
    const Neighbor within = tree.NearestWithin(queries.col(j), radius);
    if (nearest.squared_distance <= radius * radius) {
      ++inside;
      ASSERT_GE(within.index, 0) << "query " << j;
      EXPECT_EQ(within.squared_distance, nearest.squared_distance) << "query " << j;
      EXPECT_FLOAT_EQ((points.col(within.index) - queries.col(j)).squaredNorm(),
                      within.squared_distance);
    } else {
      EXPECT_EQ(within.index, -1) << "query " << j;
      EXPECT_EQ(within.squared_distance, std::numeric_limits<float>::infinity());
    }
  }
  EXPECT_GT(inside, 0u) << "no query was covered: the test would not see a missed point";
  EXPECT_LT(inside, static_cast<size_t>(queries.cols()))
      << "every query was covered: the test would not see a false hit";
}

TEST(KdTree, NearestWithinIsTheNearestPointCutAtTheRadius) {
  ExpectNearestWithinIsNearestCutAtTheRadius(RandomCloud(3000, 41), RandomCloud(400, 42, 1.5),
                                             0.05f);
  ExpectNearestWithinIsNearestCutAtTheRadius(RandomCloud(3000, 41), RandomCloud(400, 42, 1.5),
                                             0.2f);
  ExpectNearestWithinIsNearestCutAtTheRadius(LatticeCloud(1500, 9), HalfStepOffLattice(), 0.5f);
  const Points points = RandomCloud(100, 43);
  const KdTree tree(points);
  EXPECT_EQ(tree.NearestWithin(points.col(7), 0.0f).index, 7);
  EXPECT_EQ(tree.NearestWithin(Eigen::Vector3f(50, 50, 50), 1.0f).index, -1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(tree.NearestWithin(Eigen::Vector3f::Zero(), -0.1f), Error);
  EXPECT_THROW(tree.NearestWithin(Eigen::Vector3f::Zero(), nan), Error);
  EXPECT_THROW(tree.NearestWithin(Eigen::Vector3f(nan, 0, 0), 0.5f), Error);
  EXPECT_THROW(KdTree().NearestWithin(Eigen::Vector3f::Zero(), 0.5f), Error);
}

TEST(KdTree, AnyWithinRejectsBadArguments) {
  const KdTree tree(RandomCloud(10, 34));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_THROW(tree.AnyWithin(Eigen::Vector3f::Zero(), -0.1f), Error);
  EXPECT_THROW(tree.AnyWithin(Eigen::Vector3f::Zero(), nan), Error);
  EXPECT_THROW(tree.AnyWithin(Eigen::Vector3f::Zero(), inf), Error);
  EXPECT_THROW(tree.AnyWithin(Eigen::Vector3f(nan, 0, 0), 0.5f), Error);
  EXPECT_THROW(KdTree().AnyWithin(Eigen::Vector3f::Zero(), 0.5f), Error);
}

TEST(KdTree, EmptyTreeQueriesThrowFailedPrecondition) {
  const KdTree built_empty{Points(3, 0)};
  const KdTree default_constructed;
  for (const KdTree* tree : {&built_empty, &default_constructed}) {
    EXPECT_EQ(tree->size(), 0);
    try {
      tree->Nearest(Eigen::Vector3f::Zero());
      ADD_FAILURE() << "Nearest on an empty tree did not throw";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
    }
    EXPECT_THROW(tree->KNearest(Eigen::Vector3f::Zero(), 3), Error);
    EXPECT_THROW(tree->NearestAll(RandomCloud(3, 16)), Error);
  }
}

TEST(KdTree, NonFiniteQueryThrowsInvalidArgument) {
  const KdTree tree(RandomCloud(100, 17));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const Eigen::Vector3f& q :
       {Eigen::Vector3f(nan, 0, 0), Eigen::Vector3f(0, inf, 0), Eigen::Vector3f(0, 0, -inf)}) {
    try {
      tree.Nearest(q);
      ADD_FAILURE() << "Nearest accepted a non-finite query";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    }
    EXPECT_THROW(tree.KNearest(q, 2), Error);
  }
  Points queries = RandomCloud(10, 18);
  queries(1, 7) = nan;
  try {
    tree.NearestAll(queries, 3);
    ADD_FAILURE() << "NearestAll accepted a non-finite query";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("column 7"), std::string::npos) << e.what();
  }
}

TEST(KdTree, NonPositiveKThrows) {
  const KdTree tree(RandomCloud(10, 19));
  EXPECT_THROW(tree.KNearest(Eigen::Vector3f::Zero(), 0), Error);
  EXPECT_THROW(tree.KNearest(Eigen::Vector3f::Zero(), -1), Error);
}

TEST(KdTree, NonFinitePointRejectedAtBuild) {
  Points p = RandomCloud(50, 20);
  p(2, 33) = std::numeric_limits<float>::infinity();
  try {
    KdTree tree(p);
    ADD_FAILURE() << "built a tree on a non-finite point";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("33"), std::string::npos) << e.what();
  }
}

TEST(KdTree, KeepsOriginalPointsAndIndices) {
  const Points p = RandomCloud(777, 21);
  const KdTree tree(p);
  EXPECT_EQ(tree.size(), 777);
  EXPECT_TRUE(tree.points() == p);
  for (Eigen::Index i = 0; i < p.cols(); i += 37) {
    const Neighbor n = tree.Nearest(p.col(i));
    EXPECT_EQ(n.index, i);
    EXPECT_EQ(n.squared_distance, 0.0f);
  }
}

// A loose guard against an accidental brute-force search or quadratic build.
// Process CPU time, not wall time, so a loaded machine does not trip it; the
// budgets are >10x the measured Release times (about 20 ms and 35 ms) and well
// below what a brute-force search would take (5e9 distances, seconds).
TEST(KdTree, BuildAndQueryAreFast) {
#ifdef NDEBUG
  const auto CpuMs = [](std::clock_t since) {
    return 1000.0 * static_cast<double>(std::clock() - since) / CLOCKS_PER_SEC;
  };
  const Points big = RandomCloud(100000, 22);
  const std::clock_t build_start = std::clock();
  const KdTree big_tree(big);
  EXPECT_LT(CpuMs(build_start), 300.0);

  const KdTree tree(RandomCloud(50000, 23));
  const Points queries = RandomCloud(100000, 24, 1.1);
  const std::clock_t query_start = std::clock();
  const std::vector<Neighbor> result = tree.NearestAll(queries, 1);
  EXPECT_LT(CpuMs(query_start), 500.0);
  EXPECT_EQ(result.size(), 100000u);
#else
  GTEST_SKIP() << "timing only meaningful in optimized builds";
#endif
}

}  // namespace
}  // namespace r3pm
