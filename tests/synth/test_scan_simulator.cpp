#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/synth/scan_simulator.h"
#include "support/box_mesh.h"

namespace r3pm {
namespace {

TriangleMesh Box(const Eigen::Vector3f& centre, const Eigen::Vector3f& size) {
  return testing::BoxMesh(centre, size);
}

TriangleMesh UnitCube() {
  return Box(Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones());
}

// Distance from p to the surface of the unit cube centred at the origin.
double CubeSurfaceDistance(const Eigen::Vector3f& p) {
  const Eigen::Vector3d q = p.cast<double>().cwiseAbs();
  const Eigen::Vector3d outside = (q.array() - 0.5).max(0.0);
  if (outside.squaredNorm() > 0.0) return outside.norm();
  return 0.5 - q.maxCoeff();
}

ScanSettings Clean() {
  ScanSettings s;
  s.noise_sigma = 0.0;
  return s;
}

// Which faces of the unit cube the points lie on: index 2 * axis + (positive side).
std::array<int, 6> FaceCounts(const Points& points) {
  std::array<int, 6> counts{};
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    for (int axis = 0; axis < 3; ++axis)
      if (std::abs(std::abs(points(axis, i)) - 0.5f) < 1e-5f)
        ++counts[static_cast<size_t>(2 * axis + (points(axis, i) > 0 ? 1 : 0))];
  return counts;
}

TEST(ScanSimulator, CubeSeenAlongZShowsOnlyTheTopFace) {
  ScanSettings s = Clean();
  s.view_directions = {Eigen::Vector3f::UnitZ()};
  const PointCloud scan = SimulateScan(UnitCube(), s, 1);
  ASSERT_GT(scan.size(), 2000);
  EXPECT_FALSE(scan.has_normals());
  for (Eigen::Index i = 0; i < scan.size(); ++i) {
    ASSERT_NEAR(scan.points(2, i), 0.5f, 1e-5f) << "point " << i;
    ASSERT_LE(scan.points.col(i).head<2>().cwiseAbs().maxCoeff(), 0.5f + 1e-5f);
  }
}

TEST(ScanSimulator, DiagonalViewSeesTheThreeFacingFacesAndNoBackFace) {
  ScanSettings s = Clean();
  s.view_directions = {Eigen::Vector3f(1, 1, 1)};
  const PointCloud scan = SimulateScan(UnitCube(), s, 2);
  const std::array<int, 6> faces = FaceCounts(scan.points);
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_GT(faces[static_cast<size_t>(2 * axis + 1)], 500) << "axis " << axis;
    EXPECT_EQ(faces[static_cast<size_t>(2 * axis)], 0) << "back face of axis " << axis;
  }
  for (Eigen::Index i = 0; i < scan.size(); ++i)
    ASSERT_LT(CubeSurfaceDistance(scan.points.col(i)), 1e-5) << "point " << i;
}

TEST(ScanSimulator, ScanStaysInTheMeshFrame) {
  ScanSettings s = Clean();
  s.view_directions = {Eigen::Vector3f::UnitZ()};
  const TriangleMesh moved = Box({10.0f, -4.0f, 2.0f}, Eigen::Vector3f::Ones());
  const PointCloud scan = SimulateScan(moved, s, 3);
  ASSERT_GT(scan.size(), 0);
  EXPECT_NEAR(scan.points.row(2).minCoeff(), 2.5f, 1e-4f);
  EXPECT_NEAR(scan.points.row(2).maxCoeff(), 2.5f, 1e-4f);
  EXPECT_NEAR(scan.points.row(0).mean(), 10.0f, 0.05f);
}

TEST(ScanSimulator, SameSeedGivesTheSameScanAndAnotherSeedAnother) {
  ScanSettings s;
  s.viewpoints = 3;
  s.line_step = 2;
  s.density_regions = 2;
  s.keep_min = 0.6;
  s.keep_max = 0.9;
  s.outlier_fraction = 0.03;
  s.target_points = 1500;
  const TriangleMesh cube = UnitCube();
  const PointCloud a = SimulateScan(cube, s, 42);
  const PointCloud b = SimulateScan(cube, s, 42);
  const PointCloud c = SimulateScan(cube, s, 43);
  ASSERT_EQ(a.size(), 1500);
  EXPECT_EQ(a.points, b.points);
  ASSERT_EQ(c.size(), 1500);
  EXPECT_NE(a.points, c.points);
}

TEST(ScanSimulator, TargetPointsIsExactUnlessTooFewAreSeen) {
  ScanSettings s = Clean();
  s.viewpoints = 2;
  s.outlier_fraction = 0.05;
  s.target_points = 1000;
  EXPECT_EQ(SimulateScan(UnitCube(), s, 5).size(), 1000);
  s.target_points = 0;
  const Eigen::Index all = SimulateScan(UnitCube(), s, 5).size();
  s.target_points = 10 * all;
  EXPECT_EQ(SimulateScan(UnitCube(), s, 5).size(), all);  // never upsampled
}

TEST(ScanSimulator, LineStepKeepsEveryKthRow) {
  ScanSettings s = Clean();
  s.view_directions = {Eigen::Vector3f(0.2f, 1.0f, 0.4f)};
  const auto full = static_cast<double>(SimulateScan(UnitCube(), s, 6).size());
  s.line_step = 4;
  const auto swept = static_cast<double>(SimulateScan(UnitCube(), s, 6).size());
  EXPECT_NEAR(swept / full, 0.25, 0.02);
}

TEST(ScanSimulator, PlaneCropKeepsTheRequestedFraction) {
  ScanSettings s = Clean();
  s.viewpoints = 3;
  const auto full = static_cast<double>(SimulateScan(UnitCube(), s, 7).size());
  s.keep_min = s.keep_max = 0.6;
  const auto cropped = static_cast<double>(SimulateScan(UnitCube(), s, 7).size());
  EXPECT_NEAR(cropped / full, 0.6, 0.01);
}

TEST(ScanSimulator, CropByPlaneKeepsOneSideOfAPlane) {
  Rng rng(9);
  PointCloud cloud;
  cloud.points.resize(3, 10000);
  cloud.normals.resize(3, 10000);
  for (Eigen::Index i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) cloud.points(k, i) = static_cast<float>(rng.Uniform(-1, 1));
    cloud.normals.col(i) = cloud.points.col(i).normalized();
  }
  const PointCloud kept = CropByPlane(cloud, 0.3, 11);
  ASSERT_EQ(kept.size(), 3000);
  ASSERT_TRUE(kept.has_normals());
  EXPECT_EQ(kept.normals.col(0), kept.points.col(0).normalized());
  // The same seed's plane: every kept point lies below every dropped one.
  Rng replay(11);
  const Eigen::Vector3f normal = RandomUnitVector(replay).cast<float>();
  const float highest_kept = (normal.transpose() * kept.points).maxCoeff();
  const float lowest_all_above = [&] {
    float lowest = std::numeric_limits<float>::infinity();
    for (Eigen::Index i = 0; i < cloud.size(); ++i) {
      const float h = normal.dot(cloud.points.col(i));
      if (h > highest_kept) lowest = std::min(lowest, h);
    }
    return lowest;
  }();
  EXPECT_GT(lowest_all_above, highest_kept);
  Eigen::Index above = 0;
  for (Eigen::Index i = 0; i < cloud.size(); ++i)
    above += normal.dot(cloud.points.col(i)) > highest_kept ? 1 : 0;
  EXPECT_EQ(above, 7000);
  EXPECT_EQ(CropByPlane(cloud, 1.0, 11).points, cloud.points);
}

TEST(ScanSimulator, OutlierFractionIsRespected) {
  ScanSettings s = Clean();
  s.viewpoints = 2;
  s.outlier_fraction = 0.05;
  const PointCloud scan = SimulateScan(UnitCube(), s, 8);
  Eigen::Index off_surface = 0;
  for (Eigen::Index i = 0; i < scan.size(); ++i)
    off_surface += CubeSurfaceDistance(scan.points.col(i)) > 1e-4 ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(off_surface) / static_cast<double>(scan.size()), 0.05, 0.003);
  const float margin = 0.1f * std::sqrt(3.0f) / 2.0f;  // outlier_box_margin radii
  EXPECT_LE(scan.points.cwiseAbs().maxCoeff(), 0.5f + margin + 1e-5f);
}

TEST(ScanSimulator, NoiseSigmaIsRelativeToTheObjectRadius) {
  ScanSettings s;
  s.view_directions = {Eigen::Vector3f::UnitZ()};
  s.noise_sigma = 0.01;
  const PointCloud scan = SimulateScan(UnitCube(), s, 10);
  double sum_sq = 0.0;
  for (Eigen::Index i = 0; i < scan.size(); ++i) sum_sq += std::pow(scan.points(2, i) - 0.5, 2.0);
  const double rms = std::sqrt(sum_sq / static_cast<double>(scan.size()));
  const double sigma = 0.01 * std::sqrt(3.0) / 2.0;  // radius of the unit cube
  EXPECT_GT(rms, 0.85 * sigma);  // depth noise along rays at most ~30 deg off the normal
  EXPECT_LT(rms, 1.05 * sigma);
}

TEST(ScanSimulator, DensityPatchesRemovePoints) {
  ScanSettings s = Clean();
  s.viewpoints = 2;
  const Eigen::Index uniform = SimulateScan(UnitCube(), s, 12).size();
  s.density_regions = 3;
  s.density_drop = 1.0;
  const Eigen::Index patchy = SimulateScan(UnitCube(), s, 12).size();
  EXPECT_LT(patchy, uniform * 9 / 10);
  EXPECT_GT(patchy, 0);
}

void ExpectInvalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "no error thrown; expected one mentioning '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), ::testing::HasSubstr(fragment));
  }
}

TEST(ScanSimulator, BadSettingsAreRejected) {
  const TriangleMesh cube = UnitCube();
  const auto expect_bad = [&](const std::function<void(ScanSettings&)>& spoil,
                              const std::string& field) {
    ScanSettings s;
    spoil(s);
    ExpectInvalid([&] { SimulateScan(cube, s, 1); }, field);
  };
  expect_bad([](ScanSettings& s) { s.viewpoints = 0; }, "viewpoints");
  expect_bad([](ScanSettings& s) { s.viewpoints = 17; }, "viewpoints");
  expect_bad([](ScanSettings& s) { s.view_directions = {Eigen::Vector3f::Zero()}; },
             "view_directions");
  expect_bad([](ScanSettings& s) { s.keep_max = 1.5; }, "keep_max 1.5");
  expect_bad([](ScanSettings& s) { s.keep_min = 0.9, s.keep_max = 0.5; }, "keep_min");
  expect_bad([](ScanSettings& s) { s.keep_min = 0.0; }, "keep_min");
  expect_bad([](ScanSettings& s) { s.noise_sigma = std::nan(""); }, "noise_sigma");
  expect_bad([](ScanSettings& s) { s.noise_sigma = -0.1; }, "noise_sigma");
  expect_bad([](ScanSettings& s) { s.outlier_fraction = 0.6; }, "outlier_fraction");
  expect_bad([](ScanSettings& s) { s.distance_min = 1.0; }, "distance_min");
  expect_bad([](ScanSettings& s) { s.distance_max = 1.5; }, "distance_max");
  expect_bad([](ScanSettings& s) { s.image_width = 0; }, "image size");
  expect_bad([](ScanSettings& s) { s.line_step = 0; }, "line_step");
  expect_bad([](ScanSettings& s) { s.max_incidence_deg = 95.0; }, "max_incidence_deg");
  expect_bad([](ScanSettings& s) { s.density_drop = 2.0; }, "density_drop");
  expect_bad([](ScanSettings& s) { s.target_points = -1; }, "target_points");
  ExpectInvalid([] { CropByPlane(PointCloud{}, 1.5, 1); }, "keep_fraction");
}

TEST(ScanSimulator, BadMeshesAreRejected) {
  ExpectInvalid([] { SimulateScan(TriangleMesh{}, ScanSettings{}, 1); }, "has no faces");
  TriangleMesh broken = UnitCube();
  broken.faces(1, 3) = 8;
  ExpectInvalid([&] { SimulateScan(broken, ScanSettings{}, 1); }, "face index out of range");
  TriangleMesh nan = UnitCube();
  nan.vertices(0, 2) = std::numeric_limits<float>::quiet_NaN();
  ExpectInvalid([&] { SimulateScan(nan, ScanSettings{}, 1); }, "NaN");
  TriangleMesh flat = UnitCube();
  flat.vertices.setZero();
  try {
    SimulateScan(flat, ScanSettings{}, 1);
    ADD_FAILURE() << "zero-area mesh accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
  }
}

TEST(ScanSimulator, CaptureViewRejectsAVertexBehindTheCamera) {
  PinholeView view;
  view.position = Eigen::Vector3d(0, 0, 0.2);  // inside the cube
  ExpectInvalid([&] { CaptureView(UnitCube(), view, 1, 0, 90.0); }, "not in front of the camera");
  view.position = Eigen::Vector3d(0, 0, -3);
  ExpectInvalid([&] { CaptureView(UnitCube(), view, 2, 2, 90.0); }, "row_offset");
  EXPECT_GT(CaptureView(UnitCube(), view, 1, 0, 90.0).cols(), 1000);
}

}  // namespace
}  // namespace r3pm
