// The door check of a scan's geometry: what it refuses, in the scan's units, and
// that ordinary scans, far from their frame's origin or not, pass unchanged.

#include "r3pm/pipeline/scan_geometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

// A noisy patch of a box's two faces, `size` across, around `centre`.
Points Patch(float size, const Eigen::Vector3f& centre, int n = 400) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f q(u(rng), u(rng), 0.0f);
    p.col(i) = centre + size * (i % 2 ? q : Eigen::Vector3f(q.x(), 0.0f, q.y()));
  }
  return p;
}

// Scan units -> a CAD model of radius `radius` centred at the origin.
Eigen::Matrix4d ToNormalized(double radius) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() /= radius;
  return m;
}

std::string Refusal(const Points& scan, const Eigen::Matrix4d& pre, bool centred) {
  try {
    CheckScanGeometry(scan, pre, centred);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    return e.what();
  }
  return "";
}

TEST(ScanGeometry, AnOrdinaryScanPassesWithItsCentroidAndSpread) {
  // A 60 mm patch 300 mm in front of a depth camera, for a part of radius 50 mm.
  const Points scan = Patch(60.0f, {0, 0, 300});
  const ScanGeometry g = CheckScanGeometry(scan, ToNormalized(50.0), true);
  EXPECT_NEAR(g.centroid.z(), 6.0, 0.01);
  EXPECT_GT(g.spread(0), 0.2);
  EXPECT_GT(g.spread(1), 0.1);
  EXPECT_LT(g.farthest_from_centroid, 1.0);
}

TEST(ScanGeometry, HugeCoordinatesAreRefusedInTheScansUnits) {
  const Points scan = Patch(60.0f, {0, 0, 300}) * 1e25f;
  EXPECT_THAT(Refusal(scan, ToNormalized(50.0), true), HasSubstr("from their centroid"));
  Points outliers = Patch(60.0f, {0, 0, 300});
  outliers.leftCols(3).setConstant(3e38f);
  EXPECT_THAT(Refusal(outliers, ToNormalized(50.0), true), HasSubstr("unit"));
}

TEST(ScanGeometry, AFarInitialGuessIsRefusedOnlyWithoutCentring) {
  Eigen::Matrix4d pre = ToNormalized(50.0);
  pre(0, 3) = 1e300;
  const Points scan = Patch(60.0f, {0, 0, 300});
  EXPECT_THAT(Refusal(scan, pre, false), HasSubstr("initial guess"));
  EXPECT_EQ(Refusal(scan, pre, true), "");
}

TEST(ScanGeometry, CoincidentTinyAndLinearScansAreRefused) {
  EXPECT_THAT(Refusal(Points::Constant(3, 50, 4.0f), ToNormalized(50.0), true),
              HasSubstr("coincide"));
  EXPECT_THAT(Refusal(Patch(60.0f, {0, 0, 0}) * 1e-30f, ToNormalized(50.0), true),
              HasSubstr("coincide"));
  Points line(3, 100);
  for (int i = 0; i < 100; ++i) line.col(i) = Eigen::Vector3f(1, 2, 3) * static_cast<float>(i);
  EXPECT_THAT(Refusal(line, ToNormalized(50.0), true), HasSubstr("on a line"));
}

TEST(ScanGeometry, APlaneIsASurface) {
  // A one-sided scan of a plate is flat: rank two is enough.
  Points plane = Patch(60.0f, {0, 0, 0});
  plane.row(2).setZero();
  EXPECT_EQ(Refusal(plane, ToNormalized(50.0), true), "");
}

TEST(ScanGeometry, CoordinatesTooFarOutForFloatAreRefused) {
  // A 1 mm patch 10 km from its frame's origin: float holds it to about 1 mm.
  const Points far = Patch(1.0f, {1e7f, 0, 0});
  EXPECT_THAT(Refusal(far, ToNormalized(1.0), true), HasSubstr("origin of their frame"));
}

TEST(ScanGeometry, AnEmptyScanIsRefused) {
  EXPECT_THAT(Refusal(Points(3, 0), ToNormalized(1.0), true), HasSubstr("no points"));
}

}  // namespace
}  // namespace r3pm
