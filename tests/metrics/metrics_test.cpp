#include "r3pm/metrics/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

constexpr double kPi = 3.14159265358979323846;

// An n x n x n lattice of the given spacing, starting at the origin.
Points Grid(int n, float spacing) {
  Points p(3, n * n * n);
  for (int i = 0; i < n * n * n; ++i)
    p.col(i) << spacing * static_cast<float>(i % n), spacing * static_cast<float>((i / n) % n),
        spacing * static_cast<float>(i / (n * n));
  return p;
}

AlignmentQuality Evaluate(const Points& source, const Points& target, double tau, int threads = 1) {
  const KdTree tree(target);
  return EvaluateAlignment(source, target, tree, tau, threads);
}

Points Shifted(const Points& p, float dx) {
  return p.colwise() + Eigen::Vector3f(dx, 0.0f, 0.0f);
}

TEST(EvaluateAlignment, IdenticalCloudsArePerfect) {
  const Points grid = Grid(5, 1.0f);
  const AlignmentQuality q = Evaluate(grid, grid, 0.1);
  EXPECT_EQ(q.tau, 0.1);
  EXPECT_EQ(q.fitness, 1.0);
  EXPECT_EQ(q.inliers, 125);
  ASSERT_TRUE(q.inlier_rmse.has_value());
  EXPECT_EQ(*q.inlier_rmse, 0.0);
  EXPECT_EQ(q.chamfer, 0.0);
}

TEST(EvaluateAlignment, GridShiftedAlongXByHand) {
  // Target: 4 x 4 x 4 lattice of spacing 1. Source: the same shifted by 0.25
  // along x. Every source point is 0.25 from its nearest target point, so with
  // tau = 0.3 all are inliers, RMSE = 0.25. Back the other way every target
  // point has a source point at x + 0.25 (the one at x - 0.75 is farther), so
  // Chamfer = 0.25 + 0.25.
  const Points target = Grid(4, 1.0f);
  const Points source = Shifted(target, 0.25f);
  const AlignmentQuality q = Evaluate(source, target, 0.3);
  EXPECT_EQ(q.inliers, 64);
  EXPECT_DOUBLE_EQ(q.fitness, 1.0);
  ASSERT_TRUE(q.inlier_rmse.has_value());
  EXPECT_NEAR(*q.inlier_rmse, 0.25, 1e-7);
  EXPECT_NEAR(q.chamfer, 0.5, 1e-7);
}

TEST(EvaluateAlignment, PartialInliersByHand) {
  // Source: the 4 x 4 x 4 lattice shifted by 0.6 along x. The 48 source points
  // with x in {0.6, 1.6, 2.6} are 0.4 from target x in {1, 2, 3}; the 16 with
  // x = 3.6 are 0.6 from x = 3. With tau = 0.5: 48 inliers, fitness 0.75,
  // RMSE 0.4. Target to source: x = 0 is 0.6 from 0.6, x in {1, 2, 3} are 0.4
  // from 0.6/1.6/2.6. Chamfer = (48*0.4 + 16*0.6)/64 * 2 = 0.45 * 2 = 0.9.
  const Points target = Grid(4, 1.0f);
  const Points source = Shifted(target, 0.6f);
  const AlignmentQuality q = Evaluate(source, target, 0.5);
  EXPECT_EQ(q.inliers, 48);
  EXPECT_DOUBLE_EQ(q.fitness, 0.75);
  ASSERT_TRUE(q.inlier_rmse.has_value());
  EXPECT_NEAR(*q.inlier_rmse, 0.4, 1e-6);
  EXPECT_NEAR(q.chamfer, 0.9, 1e-6);
}

TEST(EvaluateAlignment, InlierThresholdIsStrict) {
  // Distances exactly 0.5 (representable) are not inliers at tau = 0.5.
  const Points target = Grid(3, 1.0f);
  const Points source = Shifted(target, 0.5f);
  EXPECT_EQ(Evaluate(source, target, 0.5).inliers, 0);
  EXPECT_EQ(Evaluate(source, target, 0.5000001).inliers, 27);
}

TEST(EvaluateAlignment, NoInliersGivesNoRmseNotZero) {
  const Points target = Grid(3, 1.0f);
  const Points source = Shifted(target, 10.0f);
  const AlignmentQuality q = Evaluate(source, target, 0.5);
  EXPECT_EQ(q.inliers, 0);
  EXPECT_EQ(q.fitness, 0.0);
  EXPECT_FALSE(q.inlier_rmse.has_value());
  EXPECT_GT(q.chamfer, 0.0);
}

TEST(EvaluateAlignment, ChamferOfTwoSinglePointsIsTwiceTheirDistance) {
  Points a(3, 1), b(3, 1);
  a << 1, 2, 3;
  b << 1, 5, 7;  // distance 5
  const AlignmentQuality q = Evaluate(a, b, 1.0);
  EXPECT_NEAR(q.chamfer, 10.0, 1e-6);
  EXPECT_FALSE(q.inlier_rmse.has_value());
}

TEST(EvaluateAlignment, ChamferIsAsymmetricInCountsButUsesBothDirections) {
  // Source: one point at the origin. Target: the origin and a point 3 away.
  // mean_x d(x, Y) = 0; mean_y d(y, X) = (0 + 3) / 2 = 1.5.
  Points source = Points::Zero(3, 1);
  Points target(3, 2);
  target << 0, 3, 0, 0, 0, 0;
  const AlignmentQuality q = Evaluate(source, target, 0.1);
  EXPECT_NEAR(q.chamfer, 1.5, 1e-9);
  EXPECT_EQ(q.fitness, 1.0);
}

TEST(EvaluateAlignment, SameFiguresForAnyThreadCount) {
  const Points target = Grid(10, 0.1f);
  Points source = Shifted(target, 0.037f);
  source.row(2).array() += 0.011f;
  const AlignmentQuality one = Evaluate(source, target, 0.04, 1);
  const AlignmentQuality four = Evaluate(source, target, 0.04, 4);
  EXPECT_EQ(one.inliers, four.inliers);
  EXPECT_EQ(one.fitness, four.fitness);
  EXPECT_EQ(one.inlier_rmse, four.inlier_rmse);
  EXPECT_EQ(one.chamfer, four.chamfer);
}

TEST(EvaluateAlignment, RejectsBadInput) {
  const Points grid = Grid(3, 1.0f);
  const KdTree tree(grid);
  for (double tau : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()})
    EXPECT_THROW(EvaluateAlignment(grid, grid, tree, tau), Error) << tau;
  EXPECT_THROW(EvaluateAlignment(Points(3, 0), grid, tree, 0.1), Error);
  const KdTree empty_tree{Points(3, 0)};
  EXPECT_THROW(EvaluateAlignment(grid, Points(3, 0), empty_tree, 0.1), Error);
  // A tree built on another cloud.
  EXPECT_THROW(EvaluateAlignment(grid, grid, KdTree(Grid(2, 1.0f)), 0.1), Error);
  Points nan = grid;
  nan(0, 4) = std::numeric_limits<float>::quiet_NaN();
  try {
    EvaluateAlignment(nan, grid, tree, 0.1);
    ADD_FAILURE() << "accepted a NaN source point";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
}

Eigen::Matrix3d AboutAxis(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * kPi / 180.0, axis.normalized()).toRotationMatrix();
}

TEST(RotationErrorDeg, KnownAngles) {
  const Eigen::Matrix3d r = AboutAxis(17.0, {1, 2, 3});
  EXPECT_NEAR(RotationErrorDeg(r, r), 0.0, 1e-5);
  EXPECT_NEAR(RotationErrorDeg(Eigen::Matrix3d::Identity(), AboutAxis(30.0, {0, 0, 1})), 30.0,
              1e-9);
  // The relative rotation is what counts, whatever the common part.
  EXPECT_NEAR(RotationErrorDeg(r, AboutAxis(30.0, {0, 1, 0}) * r), 30.0, 1e-9);
  EXPECT_NEAR(RotationErrorDeg(Eigen::Matrix3d::Identity(), AboutAxis(180.0, {1, 1, 0})), 180.0,
              1e-6);
}

TEST(RotationErrorDeg, ClampsRoundingPastOne) {
  // Slightly scaled identity: trace 3 + 3e-12 would make arccos NaN unclamped.
  const Eigen::Matrix3d almost = Eigen::Matrix3d::Identity() * (1.0 + 1e-12);
  const double e = RotationErrorDeg(Eigen::Matrix3d::Identity(), almost);
  EXPECT_FALSE(std::isnan(e));
  EXPECT_EQ(e, 0.0);
  const Eigen::Matrix3d flip = AboutAxis(180.0, {0, 0, 1}) * (1.0 + 1e-12);
  EXPECT_NEAR(RotationErrorDeg(Eigen::Matrix3d::Identity(), flip), 180.0, 1e-9);
}

TEST(RotationErrorDeg, RejectsNonFinite) {
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RotationErrorDeg(Eigen::Matrix3d::Identity(), bad), Error);
}

TEST(TranslationError, EuclideanDistance) {
  EXPECT_DOUBLE_EQ(TranslationError({1, 2, 3}, {1, 2, 3}), 0.0);
  EXPECT_DOUBLE_EQ(TranslationError({0, 0, 0}, {3, 0, 4}), 5.0);
  EXPECT_THROW(TranslationError({0, 0, std::numeric_limits<double>::infinity()}, {0, 0, 0}), Error);
}

}  // namespace
}  // namespace r3pm
