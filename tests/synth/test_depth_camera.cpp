// The depth-camera simulator: frames in the camera's frame with the true pose,
// clean frames on the surface, noise that grows with depth as set, depth edges that
// lose or mix pixels, the table and a neighbour as clutter, bad settings refused.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/synth/depth_camera.h"
#include "support/box_mesh.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

// A 60 x 40 x 20 mm block centred at the origin.
const Eigen::Vector3d kHalf(30, 20, 10);

TriangleMesh Block() {
  return testing::BoxMesh(Eigen::Vector3f::Zero(), 2 * kHalf.cast<float>());
}

// Signed distance of a part-frame point to the block's surface (outside positive).
double BlockDistance(const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p.cwiseAbs() - kHalf;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Every sensor fault off: the frame is the visible surface itself.
DepthCameraSettings Clean() {
  DepthCameraSettings s;
  s.noise_base_m = s.noise_quadratic = s.distortion_m = s.depth_unit_m = 0;
  s.edge_dropout = s.flying_pixels = s.random_dropout = 0;
  s.hole_patches = 0;
  return s;
}

Eigen::Vector3d InPart(const DepthFrame& frame, Eigen::Index i) {
  const Eigen::Matrix4d part_from_camera = frame.camera_from_part.inverse();
  return part_from_camera.topLeftCorner<3, 3>() * frame.cloud.points.col(i).cast<double>() +
         part_from_camera.topRightCorner<3, 1>();
}

TEST(DepthCamera, ACleanFrameIsTheVisibleSurfaceUnderTheTruePose) {
  for (uint64_t seed = 0; seed < 5; ++seed) {
    const DepthFrame frame = SimulateDepthFrame(Block(), Clean(), seed);
    ASSERT_GT(frame.cloud.size(), 500) << seed;
    EXPECT_GE(frame.distance_m, 0.2);
    EXPECT_LE(frame.distance_m, 0.6);
    const Eigen::Matrix3d r = frame.camera_from_part.topLeftCorner<3, 3>();
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
    double worst = 0;
    for (Eigen::Index i = 0; i < frame.cloud.size(); ++i) {
      worst = std::max(worst, std::abs(BlockDistance(InPart(frame, i))));
      // The camera frame: in front of the sensor, within the part's depth range.
      const double z = frame.cloud.points(2, i);
      EXPECT_GT(z, 1000 * frame.distance_m - 40);
      EXPECT_LT(z, 1000 * frame.distance_m + 40);
    }
    EXPECT_LT(worst, 0.01) << "mm off the surface, seed " << seed;
  }
}

TEST(DepthCamera, TheSameSeedGivesTheSameFrame) {
  const DepthCameraSettings settings;
  const DepthFrame a = SimulateDepthFrame(Block(), settings, 42);
  const DepthFrame b = SimulateDepthFrame(Block(), settings, 42);
  const DepthFrame c = SimulateDepthFrame(Block(), settings, 43);
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  EXPECT_EQ(a.cloud.points, b.cloud.points);
  EXPECT_EQ(a.camera_from_part, b.camera_from_part);
  EXPECT_NE(a.camera_from_part, c.camera_from_part);
}

TEST(DepthCamera, PixelNoiseIsWhatTheSettingsSayAtThatDepth) {
  // Same seed with and without the white noise: the same pixels, depths apart by it.
  DepthCameraSettings noisy = Clean();
  noisy.noise_base_m = 0.0005;
  noisy.noise_quadratic = 0.002;
  for (uint64_t seed : {3u, 8u}) {
    const DepthFrame clean = SimulateDepthFrame(Block(), Clean(), seed);
    const DepthFrame with_noise = SimulateDepthFrame(Block(), noisy, seed);
    ASSERT_EQ(clean.cloud.size(), with_noise.cloud.size());
    double sum = 0, sum2 = 0;
    for (Eigen::Index i = 0; i < clean.cloud.size(); ++i) {
      const double dz = with_noise.cloud.points(2, i) - clean.cloud.points(2, i);
      sum += dz;
      sum2 += dz * dz;
    }
    const double n = static_cast<double>(clean.cloud.size());
    const double sigma_mm = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    const double z = clean.distance_m;
    const double expected_mm = 1000 * (noisy.noise_base_m + noisy.noise_quadratic * z * z);
    EXPECT_NEAR(sigma_mm, expected_mm, 0.2 * expected_mm) << "at " << z << " m";
  }
}

TEST(DepthCamera, DepthEdgesLoseOrMixPixelsAndTheTableIsClutter) {
  DepthCameraSettings table = Clean();
  table.table = true;
  table.roi_margin_px = 12;
  const uint64_t seed = 5;
  const DepthFrame with_table = SimulateDepthFrame(Block(), table, seed);
  Eigen::Index off_part = 0;
  for (Eigen::Index i = 0; i < with_table.cloud.size(); ++i)
    if (std::abs(BlockDistance(InPart(with_table, i))) > 0.5) ++off_part;
  EXPECT_GT(off_part, 100) << "the table around the part is in the frame";

  DepthCameraSettings lossy = table;
  lossy.edge_dropout = 1.0;
  EXPECT_LT(SimulateDepthFrame(Block(), lossy, seed).cloud.size(), with_table.cloud.size());

  // Flying pixels: between the part and the table, on neither.
  DepthCameraSettings flying = table;
  flying.flying_pixels = 1.0;
  const DepthFrame mixed = SimulateDepthFrame(Block(), flying, seed);
  ASSERT_EQ(mixed.cloud.size(), with_table.cloud.size());
  Eigen::Index moved = 0;
  for (Eigen::Index i = 0; i < mixed.cloud.size(); ++i)
    if ((mixed.cloud.points.col(i) - with_table.cloud.points.col(i)).norm() > 2.0f) ++moved;
  EXPECT_GT(moved, 10);
}

TEST(DepthCamera, ANeighbourStandsBesideThePart) {
  DepthCameraSettings s = Clean();
  s.table = true;
  s.roi_margin_px = -1;  // the whole image
  s.distance_min_m = s.distance_max_m = 0.5;
  const TriangleMesh neighbour =
      testing::BoxMesh(Eigen::Vector3f::Zero(), Eigen::Vector3f(40, 40, 40));
  const DepthFrame alone = SimulateDepthFrame(Block(), s, 11);
  const DepthFrame beside = SimulateDepthFrame(Block(), s, 11, &neighbour);
  // The neighbour hides some table: a different frame of the same part pose.
  EXPECT_NE(alone.cloud.size(), beside.cloud.size());
  EXPECT_GT(beside.part_pixels, 0);
}

TEST(DepthCamera, ABadSettingOrAnInvisiblePartIsRefused) {
  const auto refused = [](const std::function<void(DepthCameraSettings&)>& change,
                          const std::string& names) {
    DepthCameraSettings s;
    change(s);
    try {
      SimulateDepthFrame(Block(), s, 1);
      ADD_FAILURE() << "accepted: " << names;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_THAT(e.what(), HasSubstr(names));
    }
  };
  refused([](auto& s) { s.mesh_unit_m = 0; }, "mesh_unit_m");
  refused([](auto& s) { s.distance_min_m = 0.7; }, "distance");
  refused([](auto& s) { s.width = 8; }, "image size");
  refused([](auto& s) { s.focal_px = std::nan(""); }, "focal_px");
  refused([](auto& s) { s.noise_quadratic = -1; }, "noise_quadratic");
  refused([](auto& s) { s.edge_dropout = 2; }, "edge_dropout");
  refused([](auto& s) { s.hole_patches = 100; }, "hole_patches");
  refused([](auto& s) { s.roi_margin_px = -5; }, "roi_margin_px");
  // A 1 um speck 10 m away covers no pixel.
  DepthCameraSettings far;
  far.distance_min_m = far.distance_max_m = 10.0;
  const TriangleMesh speck =
      testing::BoxMesh(Eigen::Vector3f::Zero(), Eigen::Vector3f::Constant(0.001f));
  try {
    SimulateDepthFrame(speck, far, 1);
    ADD_FAILURE() << "a part that covers no pixel was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
  }
}

}  // namespace
}  // namespace r3pm
