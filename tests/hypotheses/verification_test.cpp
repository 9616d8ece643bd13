// The verification score on simulated depth-camera frames of a bundled part:
// the true pose scores high and is seen from the frame's origin; a pose turned
// end for end scores lower even where it lays the scan on the surface; a scan
// in any other frame gets no visibility term; the tolerance follows the noise.

#include "r3pm/hypotheses/verification.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>
#include <random>

#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/refine/fine_registration.h"
#include "r3pm/synth/depth_camera.h"

namespace r3pm {
namespace {

class VerificationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mesh_ = new TriangleMesh(ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/angle_bracket.ply"));
    cad_ = CadLibrary::BuildModel("angle_bracket", *mesh_, nullptr, {});
  }
  static void TearDownTestSuite() { delete mesh_; }

  // A frame in the normalized frames the verifier works in: points, sensor, truth.
  struct Frame {
    Points scan;
    Eigen::Vector3f sensor;
    Eigen::Matrix4f truth;  // normalized scan -> normalized CAD
  };
  static Frame MakeFrame(uint64_t seed, const DepthCameraSettings& settings = {}) {
    const DepthFrame frame = SimulateDepthFrame(*mesh_, settings, seed);
    const Eigen::Matrix4d n = SimilarityMatrix(cad_->normalization);
    PointCloud cloud;
    cloud.points = TransformPoints(n, frame.cloud.points);
    Frame f;
    f.scan = Subsample(cloud, 4096, SubsampleMethod::kRandom, seed).points;
    f.sensor = cad_->normalization.translation;
    f.truth =
        (n * InverseRigid(frame.camera_from_part) * SimilarityMatrix(cad_->normalization.Inverse()))
            .cast<float>();
    return f;
  }
  static double Tau() { return 0.01 * cad_->bounding_box_diagonal * cad_->normalization.scale; }

  static TriangleMesh* mesh_;
  static std::shared_ptr<const CadModel> cad_;
};
TriangleMesh* VerificationTest::mesh_ = nullptr;
std::shared_ptr<const CadModel> VerificationTest::cad_;

TEST_F(VerificationTest, TheTruePoseExplainsTheFrameFromBothSides) {
  for (uint64_t seed : {1, 2, 3, 4}) {
    const Frame f = MakeFrame(seed);
    const Verifier verifier(f.scan, *cad_, f.sensor, Tau(), 256);
    ASSERT_TRUE(verifier.has_viewpoint()) << seed << ": a depth frame is seen from its origin";
    const VerificationScore s = verifier.Score(f.truth, Verifier::Detail::kFull);
    EXPECT_TRUE(s.visibility) << seed;
    // Flying pixels at the part's edges are not on its surface: a far, small
    // part loses up to a quarter of its frame to them.
    EXPECT_GT(s.scan_share, 0.7) << seed;
    EXPECT_GT(s.seen_share, 0.9) << seed;
    EXPECT_LT(s.seen_through, 0.05) << seed;
    EXPECT_NEAR(s.score, std::sqrt(s.scan_share * s.seen_share), 1e-12) << seed;
    // A probe scores a subset: close to the full score.
    const VerificationScore probe = verifier.Score(f.truth, Verifier::Detail::kProbe);
    EXPECT_NEAR(probe.score, s.score, 0.1) << seed;
    // The scan share alone, as the sources rank poses by, is the score's own.
    EXPECT_EQ(verifier.ScanShare(f.truth, Verifier::Detail::kFull), s.scan_share) << seed;
    EXPECT_EQ(verifier.ScanShare(f.truth, Verifier::Detail::kProbe), probe.scan_share) << seed;
  }
}

TEST_F(VerificationTest, APartTurnedEndForEndScoresBelowTheTruth) {
  // The truth turned by half a turn about each principal axis, then fitted by
  // GICP as the search would: wherever it lays the scan, the sensor would have
  // seen other surface from where it stood.
  FineSettings fine;
  int separated = 0;
  for (uint64_t seed : {1, 2, 3}) {
    const Frame f = MakeFrame(seed);
    const Verifier verifier(f.scan, *cad_, f.sensor, Tau(), 256);
    const double truth = verifier.Score(f.truth, Verifier::Detail::kFull).score;
    const auto source = FineSource::Build(f.scan, fine);
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::Matrix4f turn = Eigen::Matrix4f::Identity();
      turn.topLeftCorner<3, 3>() =
          Eigen::AngleAxisf(std::numbers::pi_v<float>, cad_->principal_axes.col(axis))
              .toRotationMatrix();
      turn.topRightCorner<3, 1>() =
          cad_->fine_centroid - turn.topLeftCorner<3, 3>() * cad_->fine_centroid;
      const FineResult flipped = RefineAlignment(*source, *cad_->fine_target, turn * f.truth, fine);
      const VerificationScore s = verifier.Score(flipped.transform, Verifier::Detail::kFull);
      EXPECT_LT(s.score, truth) << seed << " axis " << axis;
      separated += s.score < truth - 0.1;
    }
  }
  EXPECT_GE(separated, 7) << "of 9 flips, most must score clearly below the truth";
}

TEST_F(VerificationTest, TheTruncatedResidualGrowsAsTheScanLeavesTheSurface) {
  // Shifted by a fifth, then half, of tau: every point still lies within tau
  // of the part, so the share barely moves, but the residual tells them apart.
  const Frame f = MakeFrame(7);
  const Verifier verifier(f.scan, *cad_, f.sensor, Tau(), 256);
  const auto shifted = [&](double by) {
    Eigen::Matrix4f pose = f.truth;
    pose.topRightCorner<3, 1>() +=
        static_cast<float>(by * verifier.tau()) * cad_->principal_axes.col(2).normalized();
    return pose;
  };
  const double truth = verifier.TruncatedResidual(f.truth);
  const double near = verifier.TruncatedResidual(shifted(0.2));
  const double further = verifier.TruncatedResidual(shifted(0.5));
  EXPECT_GE(truth, 0.0);
  EXPECT_LT(truth, near);
  EXPECT_LT(near, further);
  // Far from the part no point is within tau: the cost saturates at 1.
  Eigen::Matrix4f away = f.truth;
  away.topRightCorner<3, 1>() += Eigen::Vector3f(50, 0, 0);
  EXPECT_DOUBLE_EQ(verifier.TruncatedResidual(away), 1.0);
}

TEST_F(VerificationTest, AScanInAnotherFrameHasNoViewpoint) {
  // The same frame moved by a rigid motion: its origin is no longer the sensor,
  // and seen from there the scan hides parts of itself.
  const Frame f = MakeFrame(5);
  Eigen::Matrix4f motion = Eigen::Matrix4f::Identity();
  motion.topLeftCorner<3, 3>() =
      Eigen::AngleAxisf(1.2f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3f centroid = f.scan.rowwise().mean();
  motion.topRightCorner<3, 1>() =
      -motion.topLeftCorner<3, 3>() * centroid;  // centred on the origin
  const Points moved =
      (motion.topLeftCorner<3, 3>() * f.scan).colwise() + motion.topRightCorner<3, 1>();
  const Verifier verifier(moved, *cad_, Eigen::Vector3f::Zero(), Tau(), 256);
  EXPECT_FALSE(verifier.has_viewpoint());
  const Eigen::Matrix4f pose = f.truth * InverseRigid(motion.cast<double>()).cast<float>();
  const VerificationScore s = verifier.Score(pose, Verifier::Detail::kFull);
  EXPECT_FALSE(s.visibility);
  EXPECT_EQ(s.score, s.scan_share);
  EXPECT_GT(s.scan_share, 0.9);
  // Without a sensor at all: the same.
  EXPECT_FALSE(Verifier(moved, *cad_, std::nullopt, Tau(), 256).has_viewpoint());
}

TEST_F(VerificationTest, TheToleranceFollowsTheScansNoise) {
  const Frame clean = MakeFrame(6);
  const Verifier quiet(clean.scan, *cad_, clean.sensor, Tau(), 256);
  EXPECT_DOUBLE_EQ(quiet.tau(), Tau()) << "a quiet frame keeps the requested tolerance";
  DepthCameraSettings noisy;
  noisy.noise_base_m = 0.004;  // 4 mm: well above 1 % of the bracket's diagonal / 3
  const Frame loud = MakeFrame(6, noisy);
  const Verifier verifier(loud.scan, *cad_, loud.sensor, Tau(), 256);
  EXPECT_GT(verifier.tau(), 1.5 * Tau());
  EXPECT_LE(verifier.tau(), 0.05 * cad_->bounding_box_diagonal * cad_->normalization.scale + 1e-9);
  EXPECT_GT(verifier.Score(loud.truth, Verifier::Detail::kFull).scan_share, 0.8);
}

TEST(ScanNoise, APlaneWithGaussianNoiseGivesItsSigma) {
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::uniform_real_distribution<float> coordinate(-1.0f, 1.0f);
  Points plane(3, 20000);
  for (Eigen::Index i = 0; i < plane.cols(); ++i)
    plane.col(i) << coordinate(rng), coordinate(rng), noise(rng);
  const ScanNoise n = EstimateScanNoise(plane);
  // The plane fitted to 13 points absorbs some of the noise: a little below sigma.
  EXPECT_GT(n.sigma, 0.006);
  EXPECT_LT(n.sigma, 0.012);
  EXPECT_GT(n.spacing, 0.0);
  EXPECT_LT(n.spacing, 0.05);
  EXPECT_EQ(EstimateScanNoise(plane.leftCols(5)).sigma, 0.0) << "too few points: nothing measured";
}

TEST_F(VerificationTest, BadInputIsRefused) {
  const Frame f = MakeFrame(1);
  EXPECT_THROW(Verifier(f.scan.leftCols(10), *cad_, f.sensor, Tau(), 256), Error);
  EXPECT_THROW(Verifier(f.scan, *cad_, f.sensor, 0.0, 256), Error);
  EXPECT_THROW(Verifier(f.scan, *cad_, f.sensor, std::numeric_limits<double>::infinity(), 256),
               Error);
  Points bad = f.scan;
  bad(0, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(Verifier(bad, *cad_, f.sensor, Tau(), 256), Error);
}

}  // namespace
}  // namespace r3pm
