#include "r3pm/geometry/radius_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {
namespace {

// Points on the unit sphere's surface, as a normalized CAD sample lies.
Points SpherePoints(Eigen::Index n, uint64_t seed) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3f v(static_cast<float>(rng.Normal()), static_cast<float>(rng.Normal()),
                      static_cast<float>(rng.Normal()));
    p.col(i) = v.normalized();
  }
  return p;
}

// Every query's answer against the KD-tree's at the same radius: the same
// distance (the same point but for ties), and none exactly when the tree has none.
void ExpectSameAsTheTree(const Points& points, float radius, const Points& queries) {
  const KdTree tree(points);
  const RadiusGrid grid(points, radius);
  int found = 0;
  for (Eigen::Index i = 0; i < queries.cols(); ++i) {
    const Neighbor expected = tree.NearestWithin(queries.col(i), radius);
    const Neighbor got = grid.NearestWithin(queries.col(i));
    ASSERT_EQ(got.index < 0, expected.index < 0) << "query " << i;
    if (got.index < 0) continue;
    ++found;
    // Within rounding: the two loops may contract their sums into FMAs differently.
    EXPECT_NEAR(got.squared_distance, expected.squared_distance,
                1e-6f * expected.squared_distance + 1e-12f)
        << "query " << i;
    EXPECT_NEAR((points.col(got.index) - queries.col(i)).squaredNorm(), got.squared_distance,
                1e-5f * got.squared_distance + 1e-12f);
  }
  EXPECT_GT(found, queries.cols() / 10) << "too few queries had a neighbour to test anything";
  EXPECT_LT(found, queries.cols()) << "every query had a neighbour: the radius was not tested";
}

TEST(RadiusGrid, AnswersAsTheKdTreeOnASurfaceSample) {
  const Points cad = SpherePoints(4096, 1);
  // Queries near the surface (as GICP's are), far from it, and outside the grid.
  Rng rng(2);
  Points queries = SpherePoints(4000, 5);
  for (Eigen::Index i = 0; i < queries.cols(); ++i) {
    if (i % 4 == 0) {
      for (int a = 0; a < 3; ++a) queries(a, i) = static_cast<float>(rng.Uniform(-1.4, 1.4));
    } else {
      queries.col(i) *= static_cast<float>(1.0 + rng.Normal(0, 0.03));
    }
  }
  for (const float radius : {0.05f, 0.1f, 0.3f}) ExpectSameAsTheTree(cad, radius, queries);
}

TEST(RadiusGrid, StaysExactWhenTheCloudNeedsWiderCells) {
  // A long, thin cloud at a radius that small would need far more than
  // kMaxCells cells of radius / 2: the cells widen, the answers do not change.
  Rng rng(3);
  Points line(3, 3000), queries(3, 3000);
  for (Eigen::Index i = 0; i < line.cols(); ++i) {
    line.col(i) << static_cast<float>(rng.Uniform(0, 1000)), static_cast<float>(rng.Uniform(0, 10)),
        static_cast<float>(rng.Uniform(0, 10));
    queries.col(i) = line.col(i) + Eigen::Vector3f(static_cast<float>(rng.Normal(0, 0.5)),
                                                   static_cast<float>(rng.Normal(0, 0.5)),
                                                   static_cast<float>(rng.Normal(0, 0.5)));
  }
  ExpectSameAsTheTree(line, 0.5f, queries);
}

TEST(RadiusGrid, ExactDuplicatesAndAPointAtTheRadiusCount) {
  Points p(3, 3);
  p << 0, 0, 1,  //
      0, 0, 0,   //
      0, 0, 0;
  const RadiusGrid grid(p, 0.5f);
  const Neighbor at_radius = grid.NearestWithin(Eigen::Vector3f(0.5f, 0, 0));
  EXPECT_EQ(at_radius.squared_distance, 0.25f);  // within: squared distance <= radius^2
  EXPECT_EQ(grid.NearestWithin(Eigen::Vector3f(1, 0, 0)).index, 2);
  EXPECT_LT(grid.NearestWithin(Eigen::Vector3f(0.1f, 0, 0)).index, 2);  // one of the duplicates
  EXPECT_EQ(grid.NearestWithin(Eigen::Vector3f(0.5f, 0.6f, 0)).index, -1);
  EXPECT_EQ(grid.NearestWithin(Eigen::Vector3f(100, 100, 100)).index, -1);  // outside the grid
  EXPECT_EQ(grid.NearestWithin(Eigen::Vector3f(-1e30f, 0, 0)).index, -1);
}

TEST(RadiusGrid, EmptyHasNoNeighbourAndBadInputThrows) {
  const RadiusGrid empty(Points(3, 0), 1.0f);
  EXPECT_EQ(empty.NearestWithin(Eigen::Vector3f::Zero()).index, -1);
  EXPECT_EQ(RadiusGrid().NearestWithin(Eigen::Vector3f::Zero()).index, -1);
  const Points p = SpherePoints(10, 4);
  EXPECT_THROW(RadiusGrid(p, 0.0f), Error);
  EXPECT_THROW(RadiusGrid(p, -1.0f), Error);
  EXPECT_THROW(RadiusGrid(p, std::numeric_limits<float>::infinity()), Error);
  EXPECT_THROW(RadiusGrid(p, std::numeric_limits<float>::quiet_NaN()), Error);
  Points bad = p;
  bad(1, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(RadiusGrid(bad, 0.1f), Error);
  const RadiusGrid grid(p, 0.1f);
  EXPECT_THROW(grid.NearestWithin(Eigen::Vector3f(0, std::nanf(""), 0)), Error);
  // A radius ten times the cloud: every list holds all 2000 points, which a
  // query would read in full.
  EXPECT_THROW(RadiusGrid(SpherePoints(2000, 6), 20.0f), Error);
  EXPECT_NO_THROW(RadiusGrid(SpherePoints(2000, 6), 0.2f));
}

}  // namespace
}  // namespace r3pm
