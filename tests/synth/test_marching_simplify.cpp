#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/synth/marching_simplify.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf_primitives.h"

namespace r3pm {
namespace {

TEST(SimplifyMesh, FlatFacedBoxKeepsItsVolumeWithFewFaces) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(40, 20, 10));
  const TriangleMesh dense = MeshSolid(Box(box), 48);
  SimplifyOptions options;
  options.max_error = 0.05 * 40.0 / 48;
  const TriangleMesh simple = SimplifyMesh(dense, options);
  EXPECT_TRUE(IsClosedAndOriented(simple));
  EXPECT_LT(simple.faces.cols(), dense.faces.cols() / 10);
  EXPECT_NEAR(SignedVolume(simple), SignedVolume(dense), 1e-3 * SignedVolume(dense));
}

TEST(SimplifyMesh, CurvedSurfaceStaysWithinTheErrorBound) {
  const double r = 10.0;
  const TriangleMesh dense = MeshSolid(Sphere(Eigen::Vector3d::Zero(), r), 40);
  SimplifyOptions options;
  options.max_error = 0.05;
  const TriangleMesh simple = SimplifyMesh(dense, options);
  EXPECT_TRUE(IsClosedAndOriented(simple));
  EXPECT_LT(simple.faces.cols(), dense.faces.cols());
  for (Eigen::Index v = 0; v < simple.vertices.cols(); ++v)
    ASSERT_NEAR(simple.vertices.col(v).norm(), r, 0.1 * 2.0 * r / 40);  // a vertex stays put
  EXPECT_NEAR(SignedVolume(simple), SignedVolume(dense), 0.01 * SignedVolume(dense));
}

TEST(SimplifyMesh, TargetFaceCountStopsEarly) {
  const TriangleMesh dense = MeshSolid(Sphere(Eigen::Vector3d::Zero(), 5.0), 24);
  SimplifyOptions options;
  options.max_error = 1.0;  // loose: only the target stops it
  options.target_faces = dense.faces.cols() / 2;
  const TriangleMesh simple = SimplifyMesh(dense, options);
  EXPECT_TRUE(IsClosedAndOriented(simple));
  EXPECT_LE(simple.faces.cols(), options.target_faces);
  EXPECT_GT(simple.faces.cols(), options.target_faces / 2);
}

TEST(SimplifyMesh, ZeroErrorKeepsTheMeshAndBadInputThrows) {
  const TriangleMesh dense = MeshSolid(Sphere(Eigen::Vector3d::Zero(), 5.0), 12);
  EXPECT_EQ(SimplifyMesh(dense, SimplifyOptions{}).faces.cols(), dense.faces.cols());
  SimplifyOptions bad;
  bad.max_error = -1.0;
  EXPECT_THROW(SimplifyMesh(dense, bad), Error);
  TriangleMesh broken = dense;
  broken.faces(0, 0) = static_cast<int>(broken.vertices.cols());
  SimplifyOptions ok;
  ok.max_error = 0.1;
  EXPECT_THROW(SimplifyMesh(broken, ok), Error);
  broken = dense;
  broken.vertices(0, 0) = std::nanf("");
  EXPECT_THROW(SimplifyMesh(broken, ok), Error);
}

}  // namespace
}  // namespace r3pm
