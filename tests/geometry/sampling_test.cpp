#include "r3pm/geometry/sampling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "r3pm/common/error.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {
namespace {

// The axis-aligned cube [-0.5, 0.5]^3, 12 outward-facing triangles.
TriangleMesh UnitCube() {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.col(i) << ((i & 1) ? 0.5f : -0.5f), ((i & 2) ? 0.5f : -0.5f),
        ((i & 4) ? 0.5f : -0.5f);
  mesh.faces.resize(3, 12);
  mesh.faces << 0, 0, 4, 4, 0, 0, 2, 2, 0, 0, 1, 1,  //
      2, 3, 5, 7, 1, 5, 6, 7, 4, 6, 3, 7,            //
      3, 1, 7, 6, 5, 4, 7, 3, 6, 2, 7, 5;
  return mesh;
}

// One 1 x 1 right triangle in the z = 0 plane plus a zero-area sliver far away.
TriangleMesh TriangleWithSliver() {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 6);
  mesh.vertices << 0, 1, 0, 10, 11, 12,  //
      0, 0, 1, 10, 10, 10,               //
      0, 0, 0, 10, 10, 10;
  mesh.faces.resize(3, 3);
  mesh.faces << 3, 0, 3,  //
      4, 1, 4,            //
      5, 2, 5;
  return mesh;
}

float MinPairwiseDistance(const Points& p) {
  float best = std::numeric_limits<float>::infinity();
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    for (Eigen::Index j = i + 1; j < p.cols(); ++j)
      best = std::min(best, (p.col(i) - p.col(j)).norm());
  return best;
}

TEST(SurfaceArea, UnitCubeIsSix) {
  EXPECT_NEAR(SurfaceArea(UnitCube()), 6.0, 1e-12);
}

TEST(SurfaceArea, RejectsOutOfRangeFaceIndex) {
  TriangleMesh mesh = UnitCube();
  mesh.faces(1, 5) = 8;
  EXPECT_THROW(SurfaceArea(mesh), Error);
}

TEST(SampleSurfaceUniform, CountAndNormalsShape) {
  const PointCloud cloud = SampleSurfaceUniform(UnitCube(), 1234, 7);
  EXPECT_EQ(cloud.size(), 1234);
  EXPECT_TRUE(cloud.has_normals());
  for (Eigen::Index i = 0; i < cloud.size(); ++i)
    EXPECT_NEAR(cloud.normals.col(i).norm(), 1.0f, 1e-6f);
}

TEST(SampleSurfaceUniform, PointsLieOnTheCubeWithOutwardFaceNormals) {
  const PointCloud cloud = SampleSurfaceUniform(UnitCube(), 3000, 8);
  int per_face[6] = {0, 0, 0, 0, 0, 0};
  for (Eigen::Index i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = cloud.points.col(i);
    EXPECT_LE(p.cwiseAbs().maxCoeff(), 0.5f + 1e-6f);
    int on_face_axis = -1;
    for (int a = 0; a < 3; ++a)
      if (std::abs(std::abs(p[a]) - 0.5f) < 1e-6f) on_face_axis = a;
    ASSERT_GE(on_face_axis, 0) << "sample " << i << " is not on the cube: " << p.transpose();
    // The face normal points out of the face the sample lies on.
    Eigen::Vector3f outward = Eigen::Vector3f::Zero();
    outward[on_face_axis] = p[on_face_axis] > 0 ? 1.0f : -1.0f;
    EXPECT_GT(cloud.normals.col(i).dot(outward), 0.999f) << "sample " << i;
    ++per_face[2 * on_face_axis + (p[on_face_axis] > 0 ? 1 : 0)];
  }
  // Equal areas, so about 500 each (binomial sd ~ 20).
  for (int count : per_face) {
    EXPECT_GT(count, 400);
    EXPECT_LT(count, 600);
  }
}

TEST(SampleSurfaceUniform, BitEqualForTheSameSeedAndDifferentForAnother) {
  const PointCloud a = SampleSurfaceUniform(UnitCube(), 500, 42);
  const PointCloud b = SampleSurfaceUniform(UnitCube(), 500, 42);
  const PointCloud c = SampleSurfaceUniform(UnitCube(), 500, 43);
  EXPECT_TRUE(a.points == b.points);
  EXPECT_TRUE(a.normals == b.normals);
  EXPECT_FALSE(a.points == c.points);
}

TEST(SampleSurfaceUniform, NeverChoosesZeroAreaFaces) {
  const PointCloud cloud = SampleSurfaceUniform(TriangleWithSliver(), 2000, 9);
  for (Eigen::Index i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = cloud.points.col(i);
    EXPECT_EQ(p.z(), 0.0f);
    EXPECT_GE(p.x(), 0.0f);
    EXPECT_GE(p.y(), 0.0f);
    EXPECT_LE(p.x() + p.y(), 1.0f + 1e-6f);
  }
}

TEST(SampleSurfaceUniform, DensityIsUniformOverTheTriangle) {
  // The sqrt trick: half the samples fall in the half of the triangle nearer the
  // right angle than the line x + y = 1/sqrt(2) (its area is exactly half).
  const PointCloud cloud = SampleSurfaceUniform(TriangleWithSliver(), 20000, 10);
  int inner = 0;
  for (Eigen::Index i = 0; i < cloud.size(); ++i)
    if (cloud.points(0, i) + cloud.points(1, i) < std::sqrt(0.5f)) ++inner;
  EXPECT_NEAR(inner / 20000.0, 0.5, 0.015);  // sd ~ 0.0035
}

TEST(SampleSurfaceUniform, RejectsBadInput) {
  EXPECT_THROW(SampleSurfaceUniform(TriangleMesh{}, 10, 1), Error);
  EXPECT_THROW(SampleSurfaceUniform(UnitCube(), 0, 1), Error);
  EXPECT_THROW(SampleSurfaceUniform(UnitCube(), -5, 1), Error);
  TriangleMesh flat = UnitCube();
  flat.vertices.setZero();
  EXPECT_THROW(SampleSurfaceUniform(flat, 10, 1), Error);
  TriangleMesh nan = UnitCube();
  nan.vertices(0, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(SampleSurfaceUniform(nan, 10, 1), Error);
  TriangleMesh bad_index = UnitCube();
  bad_index.faces(0, 0) = -1;
  EXPECT_THROW(SampleSurfaceUniform(bad_index, 10, 1), Error);
}

TEST(SampleSurfaceEven, CountDeterminismAndOnSurface) {
  const PointCloud a = SampleSurfaceEven(UnitCube(), 300, 5);
  const PointCloud b = SampleSurfaceEven(UnitCube(), 300, 5);
  ASSERT_EQ(a.size(), 300);
  EXPECT_TRUE(a.has_normals());
  EXPECT_TRUE(a.points == b.points);
  EXPECT_TRUE(a.normals == b.normals);
  for (Eigen::Index i = 0; i < a.size(); ++i)
    EXPECT_NEAR(a.points.col(i).cwiseAbs().maxCoeff(), 0.5f, 1e-6f);
}

TEST(SampleSurfaceEven, SpreadsBetterThanUniform) {
  const float uniform = MinPairwiseDistance(SampleSurfaceUniform(UnitCube(), 400, 11).points);
  const float even = MinPairwiseDistance(SampleSurfaceEven(UnitCube(), 400, 11).points);
  // Uniform samples clump (expected min distance shrinks like 1/n); even ones keep
  // a spacing near the Poisson-disk radius sqrt(6 / 400) / 2 ~ 0.06.
  EXPECT_GT(even, 3.0f * uniform);
  EXPECT_GT(even, 0.04f);
}

TEST(FarthestPointIndices, DistinctDeterministicAndWellSpread) {
  const PointCloud cloud = SampleSurfaceUniform(UnitCube(), 2000, 12);
  const auto a = FarthestPointIndices(cloud.points, 100, 3);
  const auto b = FarthestPointIndices(cloud.points, 100, 3);
  EXPECT_EQ(a, b);
  ASSERT_EQ(a.size(), 100u);
  EXPECT_EQ(std::set<Eigen::Index>(a.begin(), a.end()).size(), 100u);
  // Each new point is the farthest from those before it, so the covering
  // radius of the selection is at most the last pick's distance.
  const PointCloud chosen = Select(cloud, a);
  const KdTree tree(chosen.points);
  float covering = 0.0f;
  for (Eigen::Index i = 0; i < cloud.size(); ++i)
    covering = std::max(covering, tree.Nearest(cloud.points.col(i)).squared_distance);
  EXPECT_LE(std::sqrt(covering), MinPairwiseDistance(chosen.points) * 1.0001f);
}

TEST(FarthestPointIndices, FirstPointComesFromTheSeed) {
  const PointCloud cloud = SampleSurfaceUniform(UnitCube(), 500, 13);
  std::set<Eigen::Index> firsts;
  for (uint64_t seed = 0; seed < 10; ++seed)
    firsts.insert(FarthestPointIndices(cloud.points, 5, seed).front());
  EXPECT_GT(firsts.size(), 5u);
}

TEST(FarthestPointIndices, NeverRepeatsAnIndexOnDuplicates) {
  Points p = Points::Zero(3, 50);
  p.col(10) << 1, 0, 0;
  const auto indices = FarthestPointIndices(p, 20, 4);
  ASSERT_EQ(indices.size(), 20u);
  EXPECT_EQ(std::set<Eigen::Index>(indices.begin(), indices.end()).size(), 20u);
}

TEST(FarthestPointIndices, AllIndicesWhenAskedForAtLeastTheCount) {
  const Points p = Points::Random(3, 7);
  const std::vector<Eigen::Index> all = {0, 1, 2, 3, 4, 5, 6};
  EXPECT_EQ(FarthestPointIndices(p, 7, 1), all);
  EXPECT_EQ(FarthestPointIndices(p, 100, 1), all);
  EXPECT_THROW(FarthestPointIndices(p, 0, 1), Error);
}

TEST(RandomIndices, DistinctInRangeAndDeterministic) {
  const auto a = RandomIndices(1000, 300, 77);
  EXPECT_EQ(a, RandomIndices(1000, 300, 77));
  EXPECT_NE(a, RandomIndices(1000, 300, 78));
  ASSERT_EQ(a.size(), 300u);
  const std::set<Eigen::Index> unique(a.begin(), a.end());
  EXPECT_EQ(unique.size(), 300u);
  EXPECT_GE(*unique.begin(), 0);
  EXPECT_LT(*unique.rbegin(), 1000);
}

TEST(RandomIndices, FullDrawIsAPermutationAndBadCountsThrow) {
  auto all = RandomIndices(20, 20, 1);
  std::sort(all.begin(), all.end());
  for (Eigen::Index i = 0; i < 20; ++i) EXPECT_EQ(all[static_cast<size_t>(i)], i);
  EXPECT_TRUE(RandomIndices(5, 0, 1).empty());
  EXPECT_THROW(RandomIndices(5, 6, 1), Error);
  EXPECT_THROW(RandomIndices(5, -1, 1), Error);
}

TEST(Select, KeepsNormalsAlignedAndRejectsBadIndex) {
  PointCloud cloud;
  cloud.points.resize(3, 3);
  cloud.points << 0, 1, 2, 0, 0, 0, 0, 0, 0;
  cloud.normals = -cloud.points;
  const PointCloud s = Select(cloud, {2, 0});
  ASSERT_EQ(s.size(), 2);
  EXPECT_EQ(s.points(0, 0), 2.0f);
  EXPECT_EQ(s.normals(0, 0), -2.0f);
  EXPECT_EQ(s.points(0, 1), 0.0f);
  EXPECT_THROW(Select(cloud, {3}), Error);
  EXPECT_THROW(Select(cloud, {-1}), Error);
  cloud.normals.resize(3, 0);
  EXPECT_FALSE(Select(cloud, {1}).has_normals());
}

TEST(EvenlySpacedColumns, SpansARasterOrderedCloudAndKeepsItsOrder) {
  // A 100 x 40 "depth frame" in row order: x is the column, y the row.
  Points frame(3, 4000);
  for (int i = 0; i < 4000; ++i)
    frame.col(i) << static_cast<float>(i % 100), static_cast<float>(i / 100), 0;
  const Points picked = EvenlySpacedColumns(frame, 256);
  ASSERT_EQ(picked.cols(), 256);
  // Every tenth of the rows holds its share of the subset, within one row's worth.
  for (int band = 0; band < 10; ++band) {
    const auto in_band =
        (picked.row(1).array() >= 4.0f * band && picked.row(1).array() < 4.0f * (band + 1)).count();
    EXPECT_NEAR(static_cast<double>(in_band), 25.6, 3.0) << "rows " << 4 * band << "..";
  }
  for (Eigen::Index i = 1; i < picked.cols(); ++i)  // the frame's order, no point twice
    EXPECT_LT(picked(1, i - 1) * 100 + picked(0, i - 1), picked(1, i) * 100 + picked(0, i));
  EXPECT_EQ(EvenlySpacedColumns(frame, 4000), frame);
  EXPECT_EQ(EvenlySpacedColumns(frame, 5000).cols(), 4000);
  EXPECT_THROW(EvenlySpacedColumns(frame, 0), Error);
}

}  // namespace
}  // namespace r3pm
