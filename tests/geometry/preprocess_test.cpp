#include "r3pm/geometry/preprocess.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"

namespace r3pm {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

PointCloud IndexedCloud(Eigen::Index n) {
  PointCloud cloud;
  cloud.points.resize(3, n);
  cloud.normals.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    cloud.points.col(i) << static_cast<float>(i), 0.0f, 0.0f;
    cloud.normals.col(i) << 0.0f, 0.0f, static_cast<float>(i);  // tags the point it belongs to
  }
  return cloud;
}

Points RandomPoints(Eigen::Index n, uint64_t seed) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(a, i) = static_cast<float>(rng.Uniform(-3.0, 5.0));
  return p;
}

TEST(DropNonFinite, DropsNanAndInfKeepsOrderAndNormals) {
  PointCloud cloud = IndexedCloud(8);
  cloud.points(1, 1) = kNan;
  cloud.points(0, 4) = kInf;
  cloud.points(2, 5) = -kInf;
  EXPECT_EQ(DropNonFinite(cloud), 3);
  ASSERT_EQ(cloud.size(), 5);
  ASSERT_TRUE(cloud.has_normals());
  const float kept[] = {0, 2, 3, 6, 7};
  for (Eigen::Index i = 0; i < 5; ++i) {
    EXPECT_EQ(cloud.points(0, i), kept[i]);
    EXPECT_EQ(cloud.normals(2, i), kept[i]);
  }
}

TEST(DropNonFinite, CleanCloudUnchangedAndAllBadGivesEmpty) {
  PointCloud clean = IndexedCloud(4);
  const PointCloud before = clean;
  EXPECT_EQ(DropNonFinite(clean), 0);
  EXPECT_TRUE(clean.points == before.points);
  EXPECT_TRUE(clean.normals == before.normals);

  PointCloud bad;
  bad.points = Points::Constant(3, 3, kNan);
  EXPECT_EQ(DropNonFinite(bad), 3);
  EXPECT_TRUE(bad.empty());

  PointCloud empty;
  EXPECT_EQ(DropNonFinite(empty), 0);
}

TEST(DropNonFinite, MismatchedNormalsThrow) {
  PointCloud cloud = IndexedCloud(4);
  cloud.normals.conservativeResize(3, 3);
  EXPECT_THROW(DropNonFinite(cloud), Error);
}

TEST(VoxelDownsample, HandMadeGridGivesCentroidPerVoxel) {
  // Voxel 1 anchored at the minimum corner (0, 0, 0). Cell (0,0,0) holds three
  // points, cell (1,0,0) one, cell (0,0,2) two; listed out of order on purpose.
  PointCloud cloud;
  cloud.points.resize(3, 6);
  cloud.points << 1.5f, 0.0f, 0.2f, 0.5f, 0.3f, 0.7f,  //
      0.5f, 0.0f, 0.9f, 0.5f, 0.4f, 0.6f,              //
      0.5f, 0.0f, 2.5f, 0.3f, 2.1f, 0.6f;
  const PointCloud down = VoxelDownsample(cloud, 1.0f);
  ASSERT_EQ(down.size(), 3);
  EXPECT_FALSE(down.has_normals());
  // Sorted by cell (x, then y, then z): (0,0,0), (0,0,2), (1,0,0).
  const Eigen::Vector3f c000 =
      (Eigen::Vector3f(0.0f, 0.0f, 0.0f) + Eigen::Vector3f(0.5f, 0.5f, 0.3f) +
       Eigen::Vector3f(0.7f, 0.6f, 0.6f)) /
      3.0f;
  EXPECT_TRUE(down.points.col(0).isApprox(c000, 1e-6f)) << down.points.col(0).transpose();
  EXPECT_TRUE(down.points.col(1).isApprox(Eigen::Vector3f(0.25f, 0.65f, 2.3f), 1e-6f));
  EXPECT_TRUE(down.points.col(2).isApprox(Eigen::Vector3f(1.5f, 0.5f, 0.5f), 1e-6f));
}

TEST(VoxelDownsample, RegularGridHalvedPerAxis) {
  // A 4 x 4 x 4 lattice of spacing 1 with voxel 2: 8 cells of 8 points each.
  PointCloud cloud;
  cloud.points.resize(3, 64);
  for (int i = 0; i < 64; ++i) cloud.points.col(i) << i % 4, (i / 4) % 4, i / 16;
  const PointCloud down = VoxelDownsample(cloud, 2.0f);
  ASSERT_EQ(down.size(), 8);
  for (int v = 0; v < 8; ++v) {
    const Eigen::Vector3f expected(v & 4 ? 2.5f : 0.5f, v & 2 ? 2.5f : 0.5f, v & 1 ? 2.5f : 0.5f);
    EXPECT_TRUE(down.points.col(v).isApprox(expected, 1e-6f)) << "voxel " << v;
  }
}

TEST(VoxelDownsample, AveragesAndRenormalizesNormals) {
  PointCloud cloud;
  cloud.points = Points::Zero(3, 2);
  cloud.normals.resize(3, 2);
  cloud.normals << 1, 0, 0, 1, 0, 0;
  const PointCloud down = VoxelDownsample(cloud, 0.1f);
  ASSERT_EQ(down.size(), 1);
  ASSERT_TRUE(down.has_normals());
  EXPECT_TRUE(down.normals.col(0).isApprox(Eigen::Vector3f(1, 1, 0).normalized(), 1e-6f));
}

TEST(VoxelDownsample, DeterministicRegardlessOfInputOrder) {
  PointCloud cloud;
  cloud.points = RandomPoints(2000, 3);
  PointCloud reversed;
  reversed.points = cloud.points.rowwise().reverse();
  const PointCloud a = VoxelDownsample(cloud, 0.7f);
  const PointCloud b = VoxelDownsample(reversed, 0.7f);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT(a.size(), 2000);
  EXPECT_TRUE(a.points.isApprox(b.points, 1e-6f));
}

TEST(VoxelDownsample, RejectsBadVoxelAndOverflowingGrid) {
  PointCloud cloud;
  cloud.points = RandomPoints(10, 4);
  for (float voxel : {0.0f, -1.0f, kNan, kInf}) EXPECT_THROW(VoxelDownsample(cloud, voxel), Error);
  EXPECT_THROW(VoxelDownsample(cloud, 1e-12f), Error);  // 8 / 1e-12 cells per axis
  cloud.points(0, 3) = kNan;
  EXPECT_THROW(VoxelDownsample(cloud, 0.5f), Error);
  EXPECT_TRUE(VoxelDownsample(PointCloud{}, 0.5f).empty());
}

TEST(Subsample, UnchangedWhenSmallEnough) {
  const PointCloud cloud = IndexedCloud(10);
  for (auto method : {SubsampleMethod::kFarthest, SubsampleMethod::kRandom}) {
    const PointCloud same = Subsample(cloud, 10, method, 1);
    EXPECT_TRUE(same.points == cloud.points);
    EXPECT_TRUE(same.normals == cloud.normals);
  }
}

TEST(Subsample, ReducesToNDistinctPointsWithTheirNormals) {
  const PointCloud cloud = IndexedCloud(100);
  for (auto method : {SubsampleMethod::kFarthest, SubsampleMethod::kRandom}) {
    const PointCloud sub = Subsample(cloud, 25, method, 9);
    ASSERT_EQ(sub.size(), 25);
    ASSERT_TRUE(sub.has_normals());
    std::set<float> xs;
    for (Eigen::Index i = 0; i < 25; ++i) {
      xs.insert(sub.points(0, i));
      EXPECT_EQ(sub.normals(2, i), sub.points(0, i));
    }
    EXPECT_EQ(xs.size(), 25u);
    const PointCloud again = Subsample(cloud, 25, method, 9);
    EXPECT_TRUE(again.points == sub.points);
  }
  EXPECT_THROW(Subsample(cloud, 0, SubsampleMethod::kRandom, 1), Error);
}

TEST(Subsample, FarthestTakesOnePointFromEachFarApartCluster) {
  // Four tight clusters (radius < 0.01) at the corners of a tetrahedron of edge
  // ~14: whatever the start, farthest-point selection visits every cluster once.
  const Eigen::Vector3f corners[4] = {{0, 0, 0}, {10, 10, 0}, {10, 0, 10}, {0, 10, 10}};
  PointCloud cloud;
  cloud.points = RandomPoints(400, 8) * 0.001f;
  for (Eigen::Index i = 0; i < 400; ++i) cloud.points.col(i) += corners[i % 4];
  for (uint64_t seed = 0; seed < 5; ++seed) {
    const PointCloud sub = Subsample(cloud, 4, SubsampleMethod::kFarthest, seed);
    std::set<int> clusters;
    for (Eigen::Index i = 0; i < sub.size(); ++i)
      for (int c = 0; c < 4; ++c)
        if ((sub.points.col(i) - corners[c]).norm() < 0.01f) clusters.insert(c);
    EXPECT_EQ(clusters.size(), 4u) << "seed " << seed;
  }
}

TEST(UnitSphereNormalization, MaxRadiusOneAroundOrigin) {
  const Points cad = RandomPoints(500, 5);
  const Similarity s = UnitSphereNormalization(cad);
  const Points normalized = s.Apply(cad);
  EXPECT_LT(normalized.rowwise().mean().norm(), 1e-5f);
  EXPECT_NEAR(normalized.colwise().norm().maxCoeff(), 1.0f, 1e-6f);
}

TEST(UnitSphereNormalization, InverseRoundTrips) {
  const Points cad = RandomPoints(500, 6);
  const Similarity s = UnitSphereNormalization(cad);
  const Points back = s.Inverse().Apply(s.Apply(cad));
  // Relative to the coordinate: float keeps ~7 digits whatever the magnitude.
  for (Eigen::Index i = 0; i < cad.cols(); ++i)
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(back(a, i), cad(a, i), 1e-6f * std::max(1.0f, std::abs(cad(a, i))));
}

TEST(UnitSphereNormalization, KnownScaleAndTranslation) {
  Points cad(3, 2);
  cad << 1, 5, 2, 2, 3, 3;  // centroid (3, 2, 3), radius 2
  const Similarity s = UnitSphereNormalization(cad);
  EXPECT_FLOAT_EQ(s.scale, 0.5f);
  EXPECT_TRUE(s.translation.isApprox(Eigen::Vector3f(-1.5f, -1.0f, -1.5f)));
}

TEST(UnitSphereNormalization, RejectsEmptyDegenerateAndNonFinite) {
  EXPECT_THROW(UnitSphereNormalization(Points(3, 0)), Error);
  EXPECT_THROW(UnitSphereNormalization(Points::Constant(3, 10, 7.0f)), Error);
  EXPECT_THROW(UnitSphereNormalization(Points::Zero(3, 1)), Error);
  Points bad = RandomPoints(10, 7);
  bad(1, 2) = kNan;
  EXPECT_THROW(UnitSphereNormalization(bad), Error);
}

TEST(Centroid, MeanOfColumnsAndRejectsEmpty) {
  Points p(3, 4);
  p << 0, 2, 0, 2, 0, 0, 4, 4, 1, 1, 1, 1;
  EXPECT_TRUE(Centroid(p).isApprox(Eigen::Vector3f(1, 2, 1)));
  EXPECT_THROW(Centroid(Points(3, 0)), Error);
}

TEST(BoundingBoxDiagonal, KnownBoxAndSinglePoint) {
  Points p(3, 3);
  p << 0, 1, -2, 0, 2, 1, 5, 3, 1;  // box [-2,1] x [0,2] x [1,5]: 3, 2, 4
  EXPECT_FLOAT_EQ(BoundingBoxDiagonal(p), std::sqrt(29.0f));
  EXPECT_FLOAT_EQ(BoundingBoxDiagonal(Points::Ones(3, 1)), 0.0f);
  EXPECT_THROW(BoundingBoxDiagonal(Points(3, 0)), Error);
}

}  // namespace
}  // namespace r3pm
