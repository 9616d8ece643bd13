#include "r3pm/geometry/shape_signature.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "r3pm/geometry/sampling.h"

namespace r3pm {
namespace {

// The axis-aligned box of sides `size` centred on the origin, outward-wound.
TriangleMesh Box(const Eigen::Vector3f& size) {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.col(i) << ((i & 1) ? 0.5f : -0.5f), ((i & 2) ? 0.5f : -0.5f),
        ((i & 4) ? 0.5f : -0.5f);
  mesh.vertices = size.asDiagonal() * mesh.vertices;
  mesh.faces.resize(3, 12);
  mesh.faces << 0, 0, 4, 4, 0, 0, 2, 2, 0, 0, 1, 1,  //
      2, 3, 5, 7, 1, 5, 6, 7, 4, 6, 3, 7,            //
      3, 1, 7, 6, 5, 4, 7, 3, 6, 2, 7, 5;
  return mesh;
}

ShapeSignature SignatureOf(const TriangleMesh& mesh) {
  const PointCloud surface = SampleSurfaceUniform(mesh, 40000, 1);
  const PointCloud sample = SampleSurfaceUniform(mesh, 4096, 2);
  return ComputeShapeSignature(
      surface, sample.points, sample.normals, true,
      (mesh.vertices.rowwise().maxCoeff() - mesh.vertices.rowwise().minCoeff()).norm());
}

// What a sensor far along `eye` sees of a convex part (the faces towards it),
// moved by a rotation and a shift as a scan's frame would have it.
Points ViewOf(const TriangleMesh& mesh, const Eigen::Vector3f& eye, const Eigen::Matrix3f& turn) {
  const PointCloud dense = SampleSurfaceUniform(mesh, 20000, 3);
  Points seen(3, dense.size());
  Eigen::Index n = 0;
  for (Eigen::Index i = 0; i < dense.size(); ++i)
    if (dense.normals.col(i).dot(eye.normalized()) > 0.3f) seen.col(n++) = dense.points.col(i);
  return (turn * seen.leftCols(n)).colwise() + Eigen::Vector3f(500, -200, 900);
}

TEST(ShapeSignatureTest, OneSidedViewIsNearestItsOwnPart) {
  const TriangleMesh plate = Box({100, 60, 10}), cube = Box({70, 70, 70}), bar = Box({120, 15, 15});
  const ShapeSignature plate_shape = SignatureOf(plate), cube_shape = SignatureOf(cube),
                       bar_shape = SignatureOf(bar);
  ASSERT_FALSE(plate_shape.empty());
  EXPECT_EQ(plate_shape.rungs.size(), 3u);
  EXPECT_EQ(plate_shape.histograms.cols(), plate_shape.widths.cols());

  for (const Eigen::Vector3f& eye :
       {Eigen::Vector3f(0.3f, 0.2f, 1), Eigen::Vector3f(1, 0.5f, 0.4f)}) {
    const Eigen::Matrix3f turn =
        Eigen::AngleAxisf(1.1f, Eigen::Vector3f(1, -2, 0.5f).normalized()).toRotationMatrix();
    const Points scan = ViewOf(plate, eye, turn);
    std::vector<int> rungs = plate_shape.rungs;
    rungs.insert(rungs.end(), cube_shape.rungs.begin(), cube_shape.rungs.end());
    rungs.insert(rungs.end(), bar_shape.rungs.begin(), bar_shape.rungs.end());
    const ScanShape shape(scan, rungs);
    // A partial view's extent is at most the part's diameter, and here sees its length.
    EXPECT_LE(shape.extent(), std::sqrt(100.0f * 100 + 60 * 60 + 10 * 10));
    EXPECT_GT(shape.extent(), 90.0f);
    const double own = shape.Distance(plate_shape);
    EXPECT_LT(own, shape.Distance(cube_shape) - 0.2);
    EXPECT_LT(own, shape.Distance(bar_shape) - 0.2);
  }
}

TEST(ShapeSignatureTest, TooLittleToMeasure) {
  const TriangleMesh box = Box({10, 10, 10});
  const PointCloud few = SampleSurfaceUniform(box, 32, 1);
  EXPECT_TRUE(ComputeShapeSignature(few, few.points, few.normals, true, 17.3f).empty());
  // A scan compared with an empty signature, or at no common rung, is infinitely far.
  const ScanShape shape(few.points, {});
  EXPECT_TRUE(std::isinf(shape.Distance(ShapeSignature{})));
  EXPECT_TRUE(std::isinf(shape.Distance(SignatureOf(box))));
}

}  // namespace
}  // namespace r3pm
