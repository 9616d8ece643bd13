// FindSelfSymmetries on meshed CAD-like solids whose symmetry is known by
// construction. Every reported map is checked against a second, independent
// sample of the same mesh, so a test passes only if the map is really one.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/geometry/self_symmetry.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_features.h"
#include "r3pm/synth/sdf_primitives.h"

namespace r3pm {
namespace {

using Eigen::AlignedBox3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr Eigen::Index kSamplePoints = 4096;

double AngleDeg(const Eigen::Matrix4d& t) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(t.topLeftCorner<3, 3>())).angle() * 180.0 /
         std::numbers::pi;
}

double MeanDistance(const Points& query, const KdTree& tree) {
  double sum = 0;
  for (Eigen::Index i = 0; i < query.cols(); ++i)
    sum += std::sqrt(tree.Nearest(query.col(i)).squared_distance);
  return sum / static_cast<double>(query.cols());
}

struct Part {
  TriangleMesh mesh;
  Points sample;  // what FindSelfSymmetries sees
  Points other;   // an independent sample, for checking its answer
};

Part MakePart(const Solid& solid) {
  Part p;
  p.mesh = MeshSolid(solid, 64);
  p.sample = SampleSurfaceUniform(p.mesh, kSamplePoints, 1).points;
  p.other = SampleSurfaceUniform(p.mesh, kSamplePoints, 2).points;
  return p;
}

// Every map turns the independent sample onto the surface as closely as the
// identity does.
void ExpectMapsOntoItself(const Part& part, const SelfSymmetry& symmetry) {
  const KdTree tree(part.sample);
  const double identity = MeanDistance(part.other, tree);
  for (const Eigen::Matrix4d& t : symmetry.transforms)
    EXPECT_LT(MeanDistance(TransformPoints(t, part.other), tree), 1.3 * identity)
        << "map of " << AngleDeg(t) << " deg";
  if (symmetry.revolution_axis) {
    const Vector3d c = part.sample.rowwise().mean().cast<double>();
    for (double deg : {17.0, 88.0, 203.0}) {
      Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
      turn.topLeftCorner<3, 3>() =
          Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, *symmetry.revolution_axis)
              .toRotationMatrix();
      turn.topRightCorner<3, 1>() = c - turn.topLeftCorner<3, 3>() * c;
      EXPECT_LT(MeanDistance(TransformPoints(turn, part.other), tree), 1.3 * identity)
          << "turn of " << deg;
    }
  }
}

TEST(SelfSymmetry, BoxWithThreeDistinctSidesHasTheFourRotationsOfD2) {
  const Part box = MakePart(Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(10, 6, 3))));
  const SelfSymmetry s = FindSelfSymmetries(box.sample);
  ASSERT_EQ(s.transforms.size(), 4u);
  EXPECT_FALSE(s.revolution_axis);
  EXPECT_TRUE(s.transforms.front().isIdentity());
  for (size_t i = 1; i < 4; ++i) EXPECT_NEAR(AngleDeg(s.transforms[i]), 180.0, 1.0);
  ExpectMapsOntoItself(box, s);
}

TEST(SelfSymmetry, SixBoltFlangeHasTheTwelveRotationsOfD6) {
  const Solid disc = Cylinder(Axis::kZ, Vector2d::Zero(), 10.0, 0.0, 2.0);
  const Part flange = MakePart(Subtract(disc, BoltCircleHoles(Axis::kZ, 6, 7.0, 1.2, -1.0, 3.0)));
  const SelfSymmetry s = FindSelfSymmetries(flange.sample);
  EXPECT_FALSE(s.revolution_axis) << "the holes break the turns";
  ASSERT_EQ(s.transforms.size(), 12u);
  int turns_of_60 = 0;
  for (const Eigen::Matrix4d& t : s.transforms)
    turns_of_60 += std::abs(AngleDeg(t) - 60.0) < 1.0 && std::abs(t(2, 2)) > 0.999;
  EXPECT_EQ(turns_of_60, 2) << "+60 and -60 degrees about the flange's axis";
  ExpectMapsOntoItself(flange, s);
}

TEST(SelfSymmetry, EvenlySpacedSamplesAreJudgedAsRandomOnesAre) {
  // A farthest-point sample keeps its points apart: its own spacing would make
  // every turn of the flange look as good as the identity, holes and all.
  const Solid disc = Cylinder(Axis::kZ, Vector2d::Zero(), 10.0, 0.0, 2.0);
  Part flange = MakePart(Subtract(disc, BoltCircleHoles(Axis::kZ, 6, 7.0, 1.2, -1.0, 3.0)));
  flange.sample = SampleSurfaceEven(flange.mesh, kSamplePoints, 3).points;
  const SelfSymmetry s = FindSelfSymmetries(flange.sample);
  EXPECT_FALSE(s.revolution_axis);
  EXPECT_EQ(s.transforms.size(), 12u);
  ExpectMapsOntoItself(flange, s);
  const Part bar = MakePart(Cylinder(Axis::kX, Vector2d(1.0, -2.0), 3.0, 0.0, 20.0));
  EXPECT_TRUE(
      FindSelfSymmetries(SampleSurfaceEven(bar.mesh, kSamplePoints, 3).points).revolution_axis);
}

TEST(SelfSymmetry, RoundBarIsATurnedPartAboutItsAxis) {
  const Part bar = MakePart(Cylinder(Axis::kX, Vector2d(1.0, -2.0), 3.0, 0.0, 20.0));
  const SelfSymmetry s = FindSelfSymmetries(bar.sample);
  ASSERT_TRUE(s.revolution_axis);
  EXPECT_GT(std::abs(s.revolution_axis->x()), 0.999);
  // The identity and one end-for-end flip; the turns are in the axis.
  ASSERT_EQ(s.transforms.size(), 2u);
  EXPECT_LT((s.transforms[1].topLeftCorner<3, 3>() * Vector3d::UnitX()).x(), -0.99);
  ExpectMapsOntoItself(bar, s);
}

TEST(SelfSymmetry, KeyseatBreaksTheTurnsOfAShaft) {
  const Solid shaft = Cylinder(Axis::kZ, Vector2d::Zero(), 3.0, 0.0, 20.0);
  const Part keyed = MakePart(Subtract(shaft, Keyseat(Axis::kZ, 3.0, 1.6, 1.0, 6.0, 14.0)));
  const SelfSymmetry s = FindSelfSymmetries(keyed.sample);
  EXPECT_FALSE(s.revolution_axis);
  for (const Eigen::Matrix4d& t : s.transforms)
    EXPECT_TRUE(t.isIdentity() || AngleDeg(t) > 170.0)
        << "only the end-for-end flip may remain, got " << AngleDeg(t);
  ExpectMapsOntoItself(keyed, s);
}

TEST(SelfSymmetry, BracketWithAnOffCentreHoleHasNone) {
  const Solid l_shape = Union(Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(12, 8, 2))),
                              Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(2, 8, 9))));
  const Part bracket =
      MakePart(Subtract(l_shape, Cylinder(Axis::kZ, Vector2d(8.0, 3.0), 1.5, -1.0, 3.0)));
  const SelfSymmetry s = FindSelfSymmetries(bracket.sample);
  EXPECT_FALSE(s.symmetric());
  ASSERT_EQ(s.transforms.size(), 1u);
  EXPECT_TRUE(s.transforms.front().isIdentity());
}

TEST(SelfSymmetry, FollowsThePartWhereverItsFileHasIt) {
  const Part box = MakePart(Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(10, 6, 3))));
  const Eigen::Matrix4d pose =
      (Eigen::Translation3d(5, -7, 2) * Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()))
          .matrix();
  Part moved;
  moved.sample = TransformPoints(pose, box.sample);
  moved.other = TransformPoints(pose, box.other);
  const SelfSymmetry s = FindSelfSymmetries(moved.sample);
  EXPECT_EQ(s.transforms.size(), 4u);
  ExpectMapsOntoItself(moved, s);
}

TEST(SelfSymmetry, RefusesBadSamplesAndOptions) {
  EXPECT_THROW(FindSelfSymmetries(Points(3, 10)), Error);
  Points with_nan = Points::Random(3, 500);
  with_nan(1, 77) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(FindSelfSymmetries(with_nan), Error);
  Points line(3, 200);
  for (Eigen::Index i = 0; i < line.cols(); ++i)
    line.col(i) = Eigen::Vector3f(1, 2, 3) * static_cast<float>(i);
  EXPECT_THROW(FindSelfSymmetries(line), Error);
  EXPECT_THROW(FindSelfSymmetries(Points(3, 500).setZero()), Error);
  const Points cloud = Points::Random(3, 500);
  EXPECT_THROW(FindSelfSymmetries(cloud, {.tolerance = 0.5}), Error);
  EXPECT_THROW(FindSelfSymmetries(cloud, {.max_off_surface = -0.1}), Error);
  EXPECT_THROW(FindSelfSymmetries(cloud, {.equal_moments = 0.0}), Error);
  EXPECT_THROW(FindSelfSymmetries(cloud, {.tolerance = std::numeric_limits<double>::quiet_NaN()}),
               Error);
}

}  // namespace
}  // namespace r3pm
