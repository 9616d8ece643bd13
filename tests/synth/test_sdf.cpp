#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/synth/sdf.h"
#include "r3pm/synth/sdf_features.h"
#include "r3pm/synth/sdf_primitives.h"
#include "r3pm/synth/sdf_profile.h"

namespace r3pm {
namespace {

using Eigen::AlignedBox3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

TEST(SdfPrimitives, BoxDistanceIsExactInsideOutsideAndAtCorners) {
  const Solid box = Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(4, 2, 2)));
  EXPECT_DOUBLE_EQ(box(Vector3d(2, 1, 1)), -1.0);
  EXPECT_DOUBLE_EQ(box(Vector3d(6, 1, 1)), 2.0);
  EXPECT_DOUBLE_EQ(box(Vector3d(5, 3, 1)), std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(box(Vector3d(5, 3, 3)), std::sqrt(3.0));
}

TEST(SdfPrimitives, CylinderAlongEachAxisMeasuresRadiallyAndAxially) {
  const Solid along_x = Cylinder(Axis::kX, Vector2d(1.0, 2.0), 3.0, -5.0, 5.0);  // (y, z) centre
  EXPECT_NEAR(along_x(Vector3d(0.0, 1.0, 2.0)), -3.0, 1e-12);
  EXPECT_NEAR(along_x(Vector3d(0.0, 1.0, 7.0)), 2.0, 1e-12);
  EXPECT_NEAR(along_x(Vector3d(7.0, 1.0, 2.0)), 2.0, 1e-12);
  const Solid along_y = Cylinder(Axis::kY, Vector2d(1.0, 2.0), 3.0, 0.0, 1.0);  // (z, x) centre
  EXPECT_NEAR(along_y(Vector3d(2.0, 0.5, 1.0)), -0.5, 1e-12);
  EXPECT_TRUE(along_y.bounds.isApprox(AlignedBox3d(Vector3d(-1, 0, -2), Vector3d(5, 1, 4))));
}

TEST(SdfProfile, PolygonMatchesRectangleAndSignsEitherWinding) {
  const Profile rect = Rectangle(Eigen::AlignedBox2d(Vector2d(-1, -2), Vector2d(3, 2)));
  const Profile ccw = Polygon({{-1, -2}, {3, -2}, {3, 2}, {-1, 2}});
  const Profile cw = Polygon({{-1, -2}, {-1, 2}, {3, 2}, {3, -2}});
  Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    const Vector2d p(rng.Uniform(-4, 6), rng.Uniform(-5, 5));
    ASSERT_NEAR(ccw(p), rect(p), 1e-12);
    ASSERT_NEAR(cw(p), rect(p), 1e-12);
  }
}

TEST(SdfProfile, RegularHexagonHasItsAcrossFlatsSize) {
  const Profile hex = RegularPolygon(6, 10.0);
  EXPECT_NEAR(hex(Vector2d(5.0, 0.0)), 0.0, 1e-12);   // on a flat
  EXPECT_NEAR(hex(Vector2d(0.0, 0.0)), -5.0, 1e-12);  // centre
  const double corner = 5.0 / std::cos(std::numbers::pi / 6.0);
  EXPECT_NEAR(hex(Vector2d(corner * std::cos(std::numbers::pi / 6), corner * 0.5)), 0.0, 1e-9);
}

TEST(SdfProfile, PolarRepeatEqualsTheExplicitUnionOfRotatedCopies) {
  const int n = 7;
  const Profile repeated = PolarRepeat(Circle(Vector2d(10.0, 0.0), 2.0), n);
  Rng rng(11);
  for (int i = 0; i < 500; ++i) {
    const Vector2d p(rng.Uniform(-15, 15), rng.Uniform(-15, 15));
    double nearest = 1e9;
    for (int k = 0; k < n; ++k) {
      const double a = 2.0 * std::numbers::pi * k / n;
      nearest = std::min(nearest, (p - 10.0 * Vector2d(std::cos(a), std::sin(a))).norm() - 2.0);
    }
    ASSERT_NEAR(repeated(p), nearest, 1e-9) << p.transpose();
  }
}

TEST(SdfProfile, RevolutionOutlineKeepsTheAxisInside) {
  const Solid rod = Revolve(RevolutionOutline({{0, 0}, {2, 0}, {2, 10}, {0, 10}}), Axis::kZ);
  EXPECT_NEAR(rod(Vector3d(0, 0, 5)), -2.0, 1e-12);  // on the axis: inside, not on a boundary
  EXPECT_NEAR(rod(Vector3d(3, 0, 5)), 1.0, 1e-12);
  EXPECT_NEAR(rod(Vector3d(0, 0, 11)), 1.0, 1e-12);
}

TEST(SdfProfile, RejectsDegenerateInput) {
  EXPECT_THROW(Polygon({{0, 0}, {1, 0}}), Error);
  EXPECT_THROW(Polygon({{0, 0}, {1, 0}, {1, 0}, {0, 1}}), Error);
  EXPECT_THROW(Polygon({{0, 0}, {1, std::nan("")}, {0, 1}}), Error);
  EXPECT_THROW(Circle(Vector2d::Zero(), -1.0), Error);
  EXPECT_THROW(Circle(Vector2d::Zero(), std::numeric_limits<double>::infinity()), Error);
  EXPECT_THROW(RegularPolygon(2, 5.0), Error);
  EXPECT_THROW(RevolutionOutline({{1, 0}, {2, 0}, {2, 1}, {0, 1}}), Error);
  EXPECT_THROW(PolarRepeat(Circle(Vector2d(5, 0), 1), 0), Error);
  EXPECT_THROW(RoundedRectangle(Eigen::AlignedBox2d(Vector2d(0, 0), Vector2d(2, 2)), 1.5), Error);
  EXPECT_THROW(BoltCircleHoles(Axis::kZ, 12, 10.0, 3.0, 0.0, 1.0), Error);  // holes overlap
  EXPECT_THROW(Keyseat(Axis::kZ, 5.0, 4.0, 6.0, 0.0, 10.0), Error);         // deeper than the shaft
  EXPECT_THROW(Extrude(Circle(Vector2d::Zero(), 1.0), Axis::kZ, 2.0, 1.0), Error);
  EXPECT_THROW(ChamferedBox(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(1, 1, 1)), 0.6), Error);
  EXPECT_THROW(Union(std::vector<Solid>{}), Error);
}

TEST(SdfCsg, BooleansCombineDistancesAndBounds) {
  const Solid a = Box(AlignedBox3d(Vector3d(0, 0, 0), Vector3d(4, 4, 4)));
  const Solid b = Sphere(Vector3d(4, 2, 2), 1.0);
  EXPECT_DOUBLE_EQ(Union(a, b)(Vector3d(4.5, 2, 2)), -0.5);
  EXPECT_DOUBLE_EQ(Subtract(a, b)(Vector3d(3.5, 2, 2)), 0.5);
  EXPECT_DOUBLE_EQ(Intersect(a, b)(Vector3d(4.5, 2, 2)), 0.5);
  EXPECT_TRUE(Union(a, b).bounds.contains(Vector3d(5, 2, 2)));
  EXPECT_TRUE(Intersect(a, b).bounds.isApprox(AlignedBox3d(Vector3d(3, 1, 1), Vector3d(4, 3, 3))));
}

TEST(SdfCsg, FilletAndChamferAddMaterialOnlyInTheConcaveCorner) {
  const Solid floor = Box(AlignedBox3d(Vector3d(-10, -10, -10), Vector3d(10, 10, 0)));
  const Solid wall = Box(AlignedBox3d(Vector3d(-10, -10, -10), Vector3d(0, 10, 10)));
  const Vector3d corner(0.5, 0.0, 0.5);  // just outside both, in the inner corner
  EXPECT_GT(Union(floor, wall)(corner), 0.0);
  EXPECT_LT(FilletUnion(floor, wall, 3.0)(corner), 0.0);
  EXPECT_LT(ChamferUnion(floor, wall, 3.0)(corner), 0.0);
  const Vector3d far_on_floor(8.0, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(FilletUnion(floor, wall, 3.0)(far_on_floor), 1.0);
  EXPECT_DOUBLE_EQ(ChamferUnion(floor, wall, 3.0)(far_on_floor), 1.0);
  // The chamfer's bevel meets both faces `size` from the corner.
  EXPECT_NEAR(ChamferUnion(floor, wall, 3.0)(Vector3d(3.0, 0.0, 0.0)), 0.0, 1e-12);
}

TEST(SdfCsg, TransformMovesTheSolidRigidly) {
  const Solid rod = Cylinder(Axis::kZ, Vector2d::Zero(), 1.0, 0.0, 10.0);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Vector3d::UnitY()).toRotationMatrix();
  pose.translation() = Vector3d(1, 2, 3);
  const Solid moved = Transform(rod, pose);
  EXPECT_NEAR(moved(Vector3d(1 + 5, 2, 3)), -1.0, 1e-12);  // the axis now runs along +x
  EXPECT_TRUE(moved.bounds.contains(Vector3d(1 + 9.5, 2 + 0.5, 3 + 0.5)));
  EXPECT_NEAR(Translate(rod, Vector3d(0, 0, 5))(Vector3d(0, 0, 15)), 0.0, 1e-12);
}

// The mesher skips blocks using |f| / kSdfLipschitzBound as a distance bound.
TEST(SdfFeatures, FeatureSolidsRespectTheLipschitzBound) {
  const std::vector<Solid> solids = {
      Subtract(Extrude(SpurGearOutline(20, 2.0), Axis::kZ, 0.0, 8.0),
               BoltCircleHoles(Axis::kZ, 5, 8.0, 2.0, -1.0, 9.0)),
      Subtract(Cylinder(Axis::kZ, Vector2d::Zero(), 6.0, 0.0, 40.0),
               Keyseat(Axis::kZ, 6.0, 4.0, 2.0, 10.0, 30.0)),
      ChamferRoundEnds(Cylinder(Axis::kZ, Vector2d::Zero(), 6.0, 0.0, 40.0), Axis::kZ, 6.0, 0.0,
                       40.0, 1.0),
      ChamferUnion(Box(AlignedBox3d(Vector3d(-20, -20, -5), Vector3d(20, 20, 0))),
                   Cylinder(Axis::kZ, Vector2d::Zero(), 5.0, -1.0, 10.0), 2.0),
      FilletUnion(ChamferedBox(AlignedBox3d(Vector3d(-9, -9, -9), Vector3d(9, 9, 0)), 2.0),
                  Torus(Axis::kX, 6.0, 2.0), 2.0)};
  Rng rng(3);
  for (const Solid& solid : solids) {
    for (int i = 0; i < 2000; ++i) {
      const Vector3d p(rng.Uniform(-25, 25), rng.Uniform(-25, 25), rng.Uniform(-10, 45));
      const Vector3d q = p + Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
      ASSERT_LE(std::abs(solid(p) - solid(q)), kSdfLipschitzBound * (p - q).norm() + 1e-9);
    }
  }
}

TEST(SdfFeatures, GearHasItsTipAndRootRadii) {
  const Profile gear = SpurGearOutline(20, 2.0);  // pitch radius 20, tip 22, root 17.5
  EXPECT_LT(gear(Vector2d(21.9, 0.0)), 0.0);      // a tooth's tip is centred on +x
  EXPECT_GT(gear(Vector2d(22.1, 0.0)), 0.0);
  const double gap = std::numbers::pi / 20;  // half a pitch: between two teeth
  EXPECT_NEAR(gear(Vector2d(17.5 * std::cos(gap), 17.5 * std::sin(gap))), 0.0, 1e-9);
  EXPECT_GT(gear(Vector2d(21.0 * std::cos(gap), 21.0 * std::sin(gap))), 0.0);
}

}  // namespace
}  // namespace r3pm
