#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf_primitives.h"

namespace r3pm {
namespace {

double Area(const TriangleMesh& mesh) {
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)).cast<double>();
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f)).cast<double>();
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f)).cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

TEST(MarchingTetrahedra, SphereIsClosedOrientedWithItsVolumeAndArea) {
  const double r = 10.0;
  const TriangleMesh mesh = MeshSolid(Sphere(Eigen::Vector3d(1.0, -2.0, 3.0), r), 40);
  ASSERT_FALSE(mesh.empty());
  EXPECT_TRUE(IsClosedAndOriented(mesh));
  const double volume = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(SignedVolume(mesh), volume, 0.02 * volume);
  const double area = 4.0 * std::numbers::pi * r * r;
  // Marching tetrahedra facets zig-zag around the true surface, which adds area.
  EXPECT_NEAR(Area(mesh), area, 0.05 * area);
}

TEST(MarchingTetrahedra, SphereVertexesLieOnTheSurface) {
  const Eigen::Vector3d center(0.5, 0.25, -4.0);
  const double r = 7.0;
  const int resolution = 32;
  const TriangleMesh mesh = MeshSolid(Sphere(center, r), resolution);
  const double spacing = 2.0 * r / resolution;
  for (Eigen::Index v = 0; v < mesh.vertices.cols(); ++v)
    ASSERT_NEAR((mesh.vertices.col(v).cast<double>() - center).norm(), r, 0.1 * spacing);
}

TEST(MarchingTetrahedra, BoxGivesTheBoxVolume) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-10.0, -5.0, 0.0), Eigen::Vector3d(20.0, 5.0, 8.0));
  const TriangleMesh mesh = MeshSolid(Box(box), 60);
  EXPECT_TRUE(IsClosedAndOriented(mesh));
  // Sharp edges are cut by at most a cell's worth of bevel: about 0.5 % here.
  EXPECT_NEAR(SignedVolume(mesh), box.volume(), 0.01 * box.volume());
  const Eigen::Vector3f lo = mesh.vertices.rowwise().minCoeff();
  const Eigen::Vector3f hi = mesh.vertices.rowwise().maxCoeff();
  EXPECT_TRUE(lo.cast<double>().isApprox(box.min(), 1e-3));
  EXPECT_TRUE(hi.cast<double>().isApprox(box.max(), 1e-3));
}

TEST(MarchingTetrahedra, InvertedSolidGivesNegativeVolume) {
  // Orientation is topological (from the case table), not a normal heuristic: a
  // grid of negated values must give the same surface wound the other way.
  SdfGrid grid = SampleSdf(Sphere(Eigen::Vector3d::Zero(), 5.0), 0.5);
  for (float& v : grid.values) v = -v;
  const TriangleMesh mesh = WeldVertices(MarchTetrahedra(grid));
  EXPECT_TRUE(IsClosedAndOriented(mesh));
  EXPECT_LT(SignedVolume(mesh), -0.95 * 4.0 / 3.0 * std::numbers::pi * 125.0);
}

TEST(MarchingTetrahedra, RejectsBadResolutionAndBadGrids) {
  const Solid ball = Sphere(Eigen::Vector3d::Zero(), 1.0);
  EXPECT_THROW(MeshSolid(ball, 0), Error);
  EXPECT_THROW(MeshSolid(ball, 100000), Error);
  EXPECT_THROW(SampleSdf(ball, std::nan("")), Error);
  EXPECT_THROW(SampleSdf(ball, 1e-7), Error);  // far too many samples
  SdfGrid truncated = SampleSdf(ball, 0.25);
  truncated.values.pop_back();
  EXPECT_THROW(MarchTetrahedra(truncated), Error);
  const Solid broken{[](const Eigen::Vector3d&) { return std::nan(""); }, ball.bounds};
  EXPECT_THROW(MeshSolid(broken, 8), Error);
}

TEST(MeshChecks, DetectOpenAndMisorientedMeshes) {
  TriangleMesh mesh = MeshSolid(Sphere(Eigen::Vector3d::Zero(), 3.0), 12);
  ASSERT_TRUE(IsClosedAndOriented(mesh));
  TriangleMesh open = mesh;
  open.faces.conservativeResize(3, open.faces.cols() - 1);
  EXPECT_FALSE(IsClosedAndOriented(open));
  TriangleMesh flipped = mesh;
  std::swap(flipped.faces(1, 0), flipped.faces(2, 0));
  EXPECT_FALSE(IsClosedAndOriented(flipped));
  EXPECT_FALSE(IsClosedAndOriented(TriangleMesh{}));
}

TEST(WeldVertices, MergesCoincidentVerticesAndDropsCollapsedFaces) {
  TriangleMesh soup;
  soup.vertices.resize(3, 7);
  soup.vertices << 0, 1, 0, 1, 0, 1, 1,  //
      0, 0, 1, 0, 1, 1, 0,               //
      0, 0, 0, 0, 0, 0, 0;
  soup.faces.resize(3, 3);
  soup.faces << 0, 3, 6,  //
      1, 5, 1,            //
      2, 4, 3;            // the third face collapses: vertices 6, 1, 3 coincide
  const TriangleMesh welded = WeldVertices(soup);
  EXPECT_EQ(welded.vertices.cols(), 4);
  ASSERT_EQ(welded.faces.cols(), 2);
  EXPECT_EQ(welded.faces.col(1), Eigen::Vector3i(1, 3, 2));
}

}  // namespace
}  // namespace r3pm
