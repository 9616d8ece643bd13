#include "r3pm/geometry/face_orientations.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "r3pm/common/error.h"
#include "support/corner_plates.h"

namespace r3pm {
namespace {

// The corner part; `max_x` keeps only the points short of it (the x = 2 plate
// unseen), `noise` is the spread of a uniform jitter.
Points Corner(int n, uint64_t seed, float max_x = 3, float noise = 0) {
  return testing::CornerPlates(n, seed, -1, max_x, noise);
}

Points UnitSphere(int n, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::normal_distribution<float> g;
  Points p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
  return p;
}

const Eigen::Matrix3f kTurn =
    Eigen::AngleAxisf(2.3f, Eigen::Vector3f(0.4f, -0.7f, 0.6f).normalized()).toRotationMatrix();

double LineAngleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::min(1.0f, std::abs(a.dot(b)))) * 180.0 / std::numbers::pi;
}

double ClosestDeg(const std::vector<Eigen::Matrix3f>& rotations, const Eigen::Matrix3f& truth) {
  double best = 180;
  for (const Eigen::Matrix3f& r : rotations)
    best = std::min(best, Eigen::AngleAxisd((r.transpose() * truth).cast<double>()).angle() *
                              180.0 / std::numbers::pi);
  return best;
}

template <typename F>
void ExpectRefused(F&& call, const std::string& reason) {
  try {
    call();
    ADD_FAILURE() << "accepted, expected: " << reason;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
}

TEST(DominantFaceDirections, FindsTheThreeFacesOfATurnedCornerLargestFirst) {
  const Points corner = kTurn * Corner(3000, 1, 3, 0.005f);
  const std::vector<FaceDirection> faces = DominantFaceDirections(corner);
  ASSERT_EQ(faces.size(), 3u);
  const Eigen::Vector3f normals[] = {kTurn * Eigen::Vector3f::UnitZ(),
                                     kTurn * Eigen::Vector3f::UnitY(),
                                     kTurn * Eigen::Vector3f::UnitX()};
  const double area_share[] = {2.0 / 3.8, 1.2 / 3.8, 0.6 / 3.8};
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_LT(LineAngleDeg(faces[i].direction, normals[i]), 2.0) << i;
    EXPECT_NEAR(faces[i].direction.norm(), 1.0f, 1e-5f);
    // Points near an edge lie on no single plane, so each share is a little low.
    EXPECT_NEAR(faces[i].share, area_share[i], 0.1) << i;
  }
}

TEST(DominantFaceDirections, ACurvedSurfaceOrATinyCloudHasNone) {
  // A sphere's normals point every way: no direction holds 3 % of them.
  EXPECT_TRUE(DominantFaceDirections(UnitSphere(3000, 2), {.min_share = 0.03}).empty());
  EXPECT_TRUE(DominantFaceDirections(Corner(20, 3)).empty());  // fewer points than neighbours
  EXPECT_TRUE(DominantFaceDirections(Points(3, 0)).empty());
}

TEST(DominantFaceDirectionsOfNormals, CountsANarrowFaceThatFittedNormalsStraddle) {
  // A 0.05-wide strip along a large plate (a plate's edge face): each of its
  // normals is exact, so it is a direction of its own with its share.
  Normals normals(3, 1000);
  for (int i = 0; i < 1000; ++i)
    normals.col(i) = kTurn * (i < 900 ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitY());
  const std::vector<FaceDirection> faces = DominantFaceDirectionsOfNormals(normals);
  ASSERT_EQ(faces.size(), 2u);
  EXPECT_LT(LineAngleDeg(faces[0].direction, kTurn * Eigen::Vector3f::UnitZ()), 0.1);
  EXPECT_NEAR(faces[0].share, 0.9, 1e-9);
  EXPECT_LT(LineAngleDeg(faces[1].direction, kTurn * Eigen::Vector3f::UnitY()), 0.1);
  EXPECT_NEAR(faces[1].share, 0.1, 1e-9);
  EXPECT_TRUE(DominantFaceDirectionsOfNormals(Normals(3, 0)).empty());
  normals.col(7) *= 2.0f;
  ExpectRefused([&] { DominantFaceDirectionsOfNormals(normals); }, "normal 7 is not a unit vector");
}

TEST(FaceOrientationHypotheses, IncludeTheTruthForAScanOfTwoFaces) {
  // The scan sees the two larger plates only, turned far from the part's pose.
  const Points part = Corner(4096, 4);
  const Points scan = kTurn * Corner(1024, 5, 1.9f, 0.01f);
  const std::vector<FaceDirection> scan_faces = DominantFaceDirections(scan, kScanFaceDirections);
  ASSERT_EQ(scan_faces.size(), 2u);
  const std::vector<Eigen::Matrix3f> rotations =
      FaceOrientationHypotheses(scan_faces, DominantFaceDirections(part));
  EXPECT_LT(ClosestDeg(rotations, kTurn.transpose()), 3.0);
  // Two perpendicular directions matched to the part's three: 6 ordered pairs,
  // 2 sign pairings each that keep the angle.
  EXPECT_LE(rotations.size(), 24u);
  for (const Eigen::Matrix3f& r : rotations) EXPECT_NEAR(r.determinant(), 1.0f, 1e-4f);
}

TEST(FaceOrientationHypotheses, TurnAboutTheOnlyFaceAScanSees) {
  const std::vector<FaceDirection> part = DominantFaceDirections(Corner(4096, 6));
  ASSERT_EQ(part.size(), 3u);
  // Only the z = 0 plate: the rotation is fixed up to a turn about its normal.
  const std::vector<FaceDirection> scan = {{kTurn * Eigen::Vector3f::UnitZ(), 0.9}};
  FaceOrientationOptions options;
  options.axis_steps = 12;
  options.max_hypotheses = 1000;
  const std::vector<Eigen::Matrix3f> rotations = FaceOrientationHypotheses(scan, part, options);
  // Each of the part's directions, either sign, 12 turns each (none repeated).
  EXPECT_EQ(rotations.size(), 3u * 2u * 12u);
  EXPECT_LT(ClosestDeg(rotations, kTurn.transpose()), 15.0 + 0.1);  // half a step
  for (const Eigen::Matrix3f& r : rotations) {
    const Eigen::Vector3f mapped = r * scan[0].direction;
    const double to_part =
        std::min({LineAngleDeg(mapped, part[0].direction), LineAngleDeg(mapped, part[1].direction),
                  LineAngleDeg(mapped, part[2].direction)});
    EXPECT_LT(to_part, 0.1);  // float acos near 1
  }
}

TEST(FaceOrientationHypotheses, AreDistinctBoundedAndDeterministic) {
  const std::vector<FaceDirection> part = DominantFaceDirections(Corner(4096, 7));
  const std::vector<FaceDirection> scan = DominantFaceDirections(kTurn * Corner(2048, 8));
  const std::vector<Eigen::Matrix3f> all =
      FaceOrientationHypotheses(scan, part, {.distinct_deg = 5.0});
  ASSERT_FALSE(all.empty());
  for (size_t i = 0; i < all.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      EXPECT_GE(Eigen::AngleAxisf(all[i].transpose() * all[j]).angle() * 180.0 / std::numbers::pi,
                5.0 - 1e-3);
  const std::vector<Eigen::Matrix3f> again =
      FaceOrientationHypotheses(scan, part, {.distinct_deg = 5.0});
  ASSERT_EQ(again.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) EXPECT_TRUE(again[i].isApprox(all[i], 0.0f)) << i;
  EXPECT_EQ(FaceOrientationHypotheses(scan, part, {.max_hypotheses = 2}).size(), 2u);
  EXPECT_TRUE(FaceOrientationHypotheses({}, part).empty());
  EXPECT_TRUE(FaceOrientationHypotheses(scan, {}).empty());
}

TEST(FaceOrientations, RefuseBadInputWithItsReason) {
  Points nan = Corner(100, 9);
  nan(1, 50) = std::numeric_limits<float>::quiet_NaN();
  ExpectRefused([&] { DominantFaceDirections(nan); }, "non-finite");
  const Points ok = Corner(100, 9);
  ExpectRefused([&] { DominantFaceDirections(ok, {.neighbours = 3}); }, "neighbours");
  ExpectRefused([&] { DominantFaceDirections(ok, {.neighbours = 257}); }, "neighbours");
  ExpectRefused([&] { DominantFaceDirections(ok, {.max_surface_variation = 0}); },
                "max_surface_variation");
  ExpectRefused([&] { DominantFaceDirections(ok, {.max_surface_variation = 0.5}); },
                "max_surface_variation");
  ExpectRefused([&] { DominantFaceDirections(ok, {.cluster_deg = 0}); }, "cluster_deg");
  ExpectRefused([&] { DominantFaceDirections(ok, {.cluster_deg = 46}); }, "cluster_deg");
  ExpectRefused([&] { DominantFaceDirections(ok, {.max_directions = 0}); }, "max_directions");
  ExpectRefused([&] { DominantFaceDirections(ok, {.min_share = -0.1}); }, "min_share");
  ExpectRefused(
      [&] { DominantFaceDirections(ok, {.min_share = std::numeric_limits<double>::quiet_NaN()}); },
      "min_share");
  ExpectRefused([&] { DominantFaceDirections(ok, {.max_cluster_normals = 0}); },
                "max_cluster_normals");

  const std::vector<FaceDirection> unit = {{Eigen::Vector3f::UnitZ(), 0.5},
                                           {Eigen::Vector3f::UnitX(), 0.3}};
  ExpectRefused(
      [&] {
        FaceOrientationHypotheses({{Eigen::Vector3f(0, 0, 2), 0.5}}, unit);
      },
      "not a unit vector");
  ExpectRefused(
      [&] {
        FaceOrientationHypotheses(unit, {{Eigen::Vector3f(NAN, 0, 1), 0.5}});
      },
      "not a unit vector");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.angle_tolerance_deg = 0}); },
                "angle_tolerance_deg");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.min_pair_angle_deg = 90}); },
                "min_pair_angle_deg");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.axis_steps = 0}); }, "axis_steps");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.axis_steps = 361}); }, "axis_steps");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.distinct_deg = -1}); },
                "distinct_deg");
  ExpectRefused([&] { FaceOrientationHypotheses(unit, unit, {.max_hypotheses = 0}); },
                "max_hypotheses");
}

}  // namespace
}  // namespace r3pm
