#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/pipeline_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/metrics/metrics.h"

namespace r3pm {
namespace {

using testing::Apply;
using testing::FlangeMesh;
using ::testing::HasSubstr;
using testing::Inverse;
using testing::Motion;

class RegistrarTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cad_ = CadLibrary::BuildModel("flange", FlangeMesh(), testing::SeededNet().get(),
                                  testing::SmallLibrarySettings());
  }
  static std::shared_ptr<const CadModel> cad_;

  // A scan of the part: an independent surface sample moved by `cad_to_scan`.
  static PointCloud ScanOf(const Eigen::Matrix4d& cad_to_scan, Eigen::Index n = 3000,
                           uint64_t seed = 99) {
    PointCloud scan;
    scan.points = Apply(cad_to_scan, SampleSurfaceUniform(FlangeMesh(), n, seed).points);
    return scan;
  }
};
std::shared_ptr<const CadModel> RegistrarTest::cad_;

TEST_F(RegistrarTest, GicpAloneRecoversFifteenDegreePerturbation) {
  // 15 deg and 0.1 of the part's radius, as the pipeline acceptance test asks.
  const double radius = 1.0 / cad_->normalization.scale;
  const Eigen::Matrix4d cad_to_scan = Motion(15, Eigen::Vector3d(0.1, -0.05, 0.05) * radius);
  const Registrar registrar(testing::SeededNet());
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  const RegistrationResult r = registrar.Register(ScanOf(cad_to_scan), *cad_, options);
  const Eigen::Matrix4d expected = Inverse(cad_to_scan);
  EXPECT_LT(RotationErrorDeg(expected.topLeftCorner<3, 3>(), r.transform.topLeftCorner<3, 3>()),
            1.0);
  EXPECT_LT(TranslationError(expected.topRightCorner<3, 1>(), r.transform.topRightCorner<3, 1>()),
            0.01 * radius);
  EXPECT_GT(r.quality.fitness, 0.95);
  ASSERT_TRUE(r.quality.inlier_rmse.has_value());
  EXPECT_LT(*r.quality.inlier_rmse, r.quality.tau);
  EXPECT_EQ(r.points_received, 3000);
  EXPECT_EQ(r.non_finite_dropped, 0);
}

TEST_F(RegistrarTest, FullPathWithNetworkReturnsRigidTransform) {
  const Registrar registrar(testing::SeededNet());
  RegistrationOptions options;
  options.points = 256;
  const RegistrationResult r =
      registrar.Register(ScanOf(Motion(20, Eigen::Vector3d(5, 0, 2))), *cad_, options);
  const Eigen::Matrix3d rot = r.transform.topLeftCorner<3, 3>();
  EXPECT_NEAR(rot.determinant(), 1.0, 1e-9);
  EXPECT_LT((rot * rot.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_TRUE(r.transform.allFinite());
  // At most K: the iterations may end once the estimate stops moving.
  EXPECT_GE(r.coarse.iterations.size(), 1u);
  EXPECT_LE(r.coarse.iterations.size(), 5u);
  EXPECT_EQ(r.points_used, 256);
  EXPECT_GT(r.times.coarse_ms, 0.0);
  EXPECT_GE(r.times.total_ms, r.times.coarse_ms + r.times.fine_ms);
}

TEST_F(RegistrarTest, SameSeedGivesSameResult) {
  const Registrar registrar(testing::SeededNet());
  RegistrationOptions options;
  options.points = 256;
  options.seed = 5;
  const PointCloud scan = ScanOf(Motion(10, Eigen::Vector3d(1, 2, 3)));
  const auto a = registrar.Register(scan, *cad_, options);
  const auto b = registrar.Register(scan, *cad_, options);
  EXPECT_EQ(a.transform, b.transform);
  EXPECT_EQ(a.quality.fitness, b.quality.fitness);
}

TEST_F(RegistrarTest, NonFinitePointsAreDroppedAndCounted) {
  PointCloud scan = ScanOf(Motion(5, Eigen::Vector3d::Zero()), 500);
  scan.points(0, 3) = std::numeric_limits<float>::quiet_NaN();
  scan.points(2, 7) = std::numeric_limits<float>::infinity();
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  const auto r = registrar.Register(scan, *cad_, options);
  EXPECT_EQ(r.points_received, 500);
  EXPECT_EQ(r.non_finite_dropped, 2);
  EXPECT_TRUE(r.transform.allFinite());
}

TEST_F(RegistrarTest, TooFewValidPointsIsAnError) {
  PointCloud scan = ScanOf(Eigen::Matrix4d::Identity(), 20);
  for (int i = 0; i < 10; ++i) scan.points(0, i) = std::numeric_limits<float>::quiet_NaN();
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  try {
    registrar.Register(scan, *cad_, options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
    EXPECT_THAT(e.what(), HasSubstr("10 valid points"));
    EXPECT_THAT(e.what(), HasSubstr("10 non-finite"));
  }
}

TEST_F(RegistrarTest, CoarseWithoutNetworkIsAnError) {
  const Registrar registrar(nullptr);
  EXPECT_THROW(registrar.Register(ScanOf(Eigen::Matrix4d::Identity(), 100), *cad_, {}), Error);
}

TEST_F(RegistrarTest, BadOptionsAreRejectedByName) {
  RegistrationOptions o;
  o.iterations = 0;
  EXPECT_THAT([&] { ValidateOptions(o); },
              ::testing::ThrowsMessage<Error>(HasSubstr("iterations")));
  o = {};
  o.points = 3;
  EXPECT_THAT([&] { ValidateOptions(o); }, ::testing::ThrowsMessage<Error>(HasSubstr("points")));
  o = {};
  o.tolerance = -1;
  EXPECT_THAT([&] { ValidateOptions(o); }, ::testing::ThrowsMessage<Error>(HasSubstr("tolerance")));
  o = {};
  Eigen::Matrix4d bad = Eigen::Matrix4d::Identity();
  bad(0, 0) = 2;
  o.initial_guess = bad;
  EXPECT_THAT([&] { ValidateOptions(o); },
              ::testing::ThrowsMessage<Error>(HasSubstr("initial_guess")));
}

TEST_F(RegistrarTest, ScanInMetresComesBackInMetres) {
  // The CAD part is in mm; the scan in m. The transform must map metres to the
  // CAD frame expressed in metres.
  const double radius_mm = 1.0 / cad_->normalization.scale;
  const Eigen::Matrix4d cad_to_scan_mm = Motion(8, Eigen::Vector3d(0.05, 0.02, -0.03) * radius_mm);
  PointCloud scan = ScanOf(cad_to_scan_mm);
  scan.points *= 1e-3f;
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  options.scan_to_cad_scale = UnitScale(LengthUnit::kMetre, LengthUnit::kMillimetre);
  const auto r = registrar.Register(scan, *cad_, options);
  Eigen::Matrix4d expected = Inverse(cad_to_scan_mm);
  expected.topRightCorner<3, 1>() *= 1e-3;
  EXPECT_LT(RotationErrorDeg(expected.topLeftCorner<3, 3>(), r.transform.topLeftCorner<3, 3>()),
            1.0);
  EXPECT_LT(TranslationError(expected.topRightCorner<3, 1>(), r.transform.topRightCorner<3, 1>()),
            0.01 * radius_mm * 1e-3);
  EXPECT_NEAR(r.quality.tau, 0.01 * cad_->bounding_box_diagonal * 1e-3, 1e-9);
  EXPECT_GT(r.quality.fitness, 0.9);
}

TEST_F(RegistrarTest, InitialGuessIsUsed) {
  // 60 degrees is beyond GICP's basin; a close initial guess brings it back.
  const Eigen::Matrix4d cad_to_scan = Motion(60, Eigen::Vector3d(3, 1, 2));
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  options.initial_guess = Inverse(Motion(55, Eigen::Vector3d(3, 1, 2)));
  const auto r = registrar.Register(ScanOf(cad_to_scan), *cad_, options);
  const Eigen::Matrix4d expected = Inverse(cad_to_scan);
  EXPECT_LT(RotationErrorDeg(expected.topLeftCorner<3, 3>(), r.transform.topLeftCorner<3, 3>()),
            1.0);
}

TEST_F(RegistrarTest, NoInliersGivesUndefinedRmse) {
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  options.fine.method = FineMethod::kNone;
  options.tolerance = 1e-9;  // nothing is that close
  PointCloud scan = ScanOf(Eigen::Matrix4d::Identity(), 200);
  const auto r = registrar.Register(scan, *cad_, options);
  EXPECT_EQ(r.quality.inliers, 0);
  EXPECT_EQ(r.quality.fitness, 0.0);
  EXPECT_FALSE(r.quality.inlier_rmse.has_value());
}

TEST_F(RegistrarTest, StageHookCanAbandonTheRequest) {
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  std::vector<Stage> seen;
  auto hook = [&](Stage s) {
    seen.push_back(s);
    if (s == Stage::kFine) throw Error(ErrorCode::kDeadlineExceeded, "deadline passed before fine");
  };
  EXPECT_THROW(
      registrar.Register(ScanOf(Eigen::Matrix4d::Identity(), 100), *cad_, options, nullptr, hook),
      Error);
  // The hypotheses stage calls the hook before each of its probes: once at least.
  ASSERT_GE(seen.size(), 4u);
  EXPECT_EQ(seen[0], Stage::kPreprocess);
  EXPECT_EQ(seen[1], Stage::kCoarse);
  EXPECT_EQ(seen[2], Stage::kHypotheses);
  EXPECT_EQ(seen.back(), Stage::kFine);
  for (size_t i = 2; i + 1 < seen.size(); ++i) EXPECT_EQ(seen[i], Stage::kHypotheses) << i;
}

TEST_F(RegistrarTest, AFailureInsideAStageIsReportedAsTheServicesOwnNotAsBadInput) {
  // A scan that passed the door check cannot be "invalid" any more: whatever a
  // stage throws then is an internal error naming the stage.
  const Registrar registrar(nullptr);
  RegistrationOptions options;
  options.coarse = CoarseMethod::kNone;
  const auto error_when_throwing_at = [&](Stage at) {
    const StageHook hook = [at](Stage s) {
      if (s == at) throw Error(ErrorCode::kInvalidArgument, "KdTree: radius must be finite");
    };
    try {
      registrar.Register(ScanOf(Eigen::Matrix4d::Identity(), 100), *cad_, options, nullptr, hook);
    } catch (const Error& e) {
      return e;
    }
    return Error(ErrorCode::kInternal, "no error");
  };
  const Error inside = error_when_throwing_at(Stage::kEvaluate);
  EXPECT_EQ(inside.code(), ErrorCode::kInternal);
  EXPECT_THAT(
      inside.what(),
      ::testing::HasSubstr("the evaluate stage failed on a scan that passed every input check"));
  // Before the door the caller's input is named as it is.
  const Error before = error_when_throwing_at(Stage::kPreprocess);
  EXPECT_EQ(before.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(before.what(), ::testing::HasSubstr("KdTree: radius must be finite"));
}

}  // namespace
}  // namespace r3pm
