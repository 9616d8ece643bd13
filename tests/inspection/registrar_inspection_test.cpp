// The inspect stage inside Registrar::Register: run on request only, after the
// evaluate stage, with the registration's pose, units and tolerance.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "inspection/inspection_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

class RegistrarInspectionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    CadLibrarySettings settings;
    settings.network_points = 64;
    settings.fine_points = 1024;
    settings.evaluation_points = 2048;
    // A plain block: started at the identity, GICP stays there.
    cad_ = CadLibrary::BuildModel("block", testing::BoxSpanning({-50, -30, -20}, {50, 30, 20}),
                                  nullptr, settings);
  }
  static std::shared_ptr<const CadModel> cad_;

  // A scan of the block with 0.01 mm noise, in the CAD frame.
  static PointCloud Scan(Eigen::Index n) {
    PointCloud scan;
    scan.points = SampleSurfaceUniform(cad_->surface->mesh(), n, 21).points;
    Rng rng(22);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) scan.points(k, i) += static_cast<float>(rng.Normal(0, 0.01));
    return scan;
  }

  static RegistrationOptions Options() {
    RegistrationOptions options;
    options.coarse = CoarseMethod::kNone;
    options.initial_guess = Eigen::Matrix4d::Identity();
    return options;
  }
};
std::shared_ptr<const CadModel> RegistrarInspectionTest::cad_;

TEST_F(RegistrarInspectionTest, InspectsAfterEvaluatingWhenAsked) {
  const Registrar registrar(nullptr);
  RegistrationOptions options = Options();
  options.inspection = InspectionSettings{};
  options.inspection->per_point = true;
  std::vector<Stage> seen;
  const PointCloud scan = Scan(3000);
  const RegistrationResult r =
      registrar.Register(scan, *cad_, options, nullptr, [&](Stage s) { seen.push_back(s); });
  ASSERT_TRUE(r.inspection.has_value());
  const InspectionReport& report = *r.inspection;
  EXPECT_EQ(report.inspected, 3000u);
  EXPECT_EQ(report.deviations.size(), 3000u);
  EXPECT_LT(std::abs(report.deviation.mean), 0.005);
  EXPECT_LT(report.deviation.std, 0.05);  // the noise and GICP's last 0.001 rad
  EXPECT_EQ(report.out_of_tolerance, 0u);
  // The gate follows the registration's tolerance (1 % of the diagonal, 1.23 mm)
  // only when it is wider than 3 x the widest band.
  EXPECT_DOUBLE_EQ(report.max_deviation, 3.0);
  // Coverage radius: the tolerance plus the scan's spacing, known from the
  // hypotheses' noise estimate (the scan is smaller than their sample).
  EXPECT_GT(report.coverage_radius, r.quality.tau);
  EXPECT_LT(report.coverage_radius, r.quality.tau + 3.0);
  EXPECT_GT(report.coverage, 0.9);
  ASSERT_GE(seen.size(), 2u);
  EXPECT_EQ(seen.back(), Stage::kInspect);
  EXPECT_EQ(seen[seen.size() - 2], Stage::kEvaluate);
  EXPECT_STREQ(ToString(Stage::kInspect), "inspect");
  EXPECT_GT(r.times.inspect_ms, 0.0);
  EXPECT_GE(r.times.total_ms, r.times.evaluate_ms + r.times.inspect_ms);
}

TEST_F(RegistrarInspectionTest, ALargeScanHasItsSpacingMeasuredByInspect) {
  const Registrar registrar(nullptr);
  RegistrationOptions options = Options();
  options.inspection = InspectionSettings{};
  const RegistrationResult r = registrar.Register(Scan(40000), *cad_, options);
  ASSERT_TRUE(r.inspection.has_value());
  EXPECT_EQ(r.inspection->inspected, 40000u);
  // 40000 points on 24800 mm²: a spacing well below the 4096-point sample's.
  EXPECT_GT(r.inspection->coverage_radius, r.quality.tau);
  EXPECT_LT(r.inspection->coverage_radius, r.quality.tau + 0.6);
  EXPECT_GT(r.inspection->coverage, 0.97);
}

TEST_F(RegistrarInspectionTest, NoInspectionUnlessAsked) {
  const Registrar registrar(nullptr);
  std::vector<Stage> seen;
  const RegistrationResult r = registrar.Register(Scan(3000), *cad_, Options(), nullptr,
                                                  [&](Stage s) { seen.push_back(s); });
  EXPECT_FALSE(r.inspection.has_value());
  EXPECT_EQ(r.times.inspect_ms, 0.0);
  for (Stage s : seen) EXPECT_NE(s, Stage::kInspect);
}

TEST_F(RegistrarInspectionTest, BadSettingsAndMissingSurfacesAreRefusedUpFront) {
  const Registrar registrar(nullptr);
  RegistrationOptions options = Options();
  options.inspection = InspectionSettings{};
  options.inspection->bands = {0.2, 0.1};
  try {
    ValidateOptions(options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_THAT(e.what(), HasSubstr("invalid option: inspection: bands[1] (0.1)"));
  }
  options.inspection->bands.clear();
  CadModel bare = *cad_;
  bare.surface.reset();
  try {
    registrar.Register(Scan(3000), bare, options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
    EXPECT_THAT(e.what(), HasSubstr("no surface"));
  }
}

}  // namespace
}  // namespace r3pm
