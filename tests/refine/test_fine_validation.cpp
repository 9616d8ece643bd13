#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/refine/fine_registration.h"
#include "refine/refine_fixtures.h"

namespace r3pm {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Runs `call`, expects an r3pm::Error of `code` whose message contains `fragment`.
void ExpectError(const std::function<void()>& call, ErrorCode code, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "no error thrown; expected one mentioning '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_THAT(e.what(), ::testing::HasSubstr(fragment));
  }
}

class FineValidation : public ::testing::Test {
 protected:
  FineValidation()
      : cloud_(SampleSurfaceUniform(testing::AsymmetricPart(), 500, 7).points),
        target_(FineTarget::Build(cloud_, FineSettings{})) {}
  Points cloud_;
  std::shared_ptr<const FineTarget> target_;
};

TEST_F(FineValidation, RejectsEmptyTooSmallAndNonFiniteSources) {
  const Eigen::Matrix4f identity = Eigen::Matrix4f::Identity();
  const FineSettings gicp;
  ExpectError([&] { RefineAlignment(Points(3, 0), *target_, identity, gicp); },
              ErrorCode::kInvalidArgument, "at least 20 points, got 0");
  ExpectError([&] { RefineAlignment(cloud_.leftCols(19), *target_, identity, gicp); },
              ErrorCode::kInvalidArgument, "at least 20 points, got 19");
  FineSettings icp;
  icp.method = FineMethod::kIcp;
  ExpectError([&] { RefineAlignment(cloud_.leftCols(2), *target_, identity, icp); },
              ErrorCode::kInvalidArgument, "at least 3 points, got 2");
  Points bad = cloud_;
  bad(1, 42) = kNaN;
  ExpectError([&] { RefineAlignment(bad, *target_, identity, gicp); }, ErrorCode::kInvalidArgument,
              "point 42 has a NaN or infinite coordinate");
  bad(1, 42) = std::numeric_limits<float>::infinity();
  ExpectError([&] { RefineAlignment(bad, *target_, identity, icp); }, ErrorCode::kInvalidArgument,
              "point 42 has a NaN or infinite coordinate");
  Points huge = cloud_;
  huge(0, 3) = 3e38f;  // finite, but the initial pose pushes it past float's range
  Eigen::Matrix4f shift = identity;
  shift(0, 3) = 1e38f;
  ExpectError([&] { RefineAlignment(huge, *target_, shift, gicp); }, ErrorCode::kInvalidArgument,
              "point 3 overflows float");
}

TEST_F(FineValidation, PreparedSourceRejectsBadPointsAndAMismatchedMethod) {
  const Eigen::Matrix4f identity = Eigen::Matrix4f::Identity();
  FineSettings icp;
  icp.method = FineMethod::kIcp;
  ExpectError([&] { FineSource::Build(cloud_.leftCols(19), FineSettings{}); },
              ErrorCode::kInvalidArgument, "at least 20 points, got 19");
  Points bad = cloud_;
  bad(2, 7) = kNaN;
  ExpectError([&] { FineSource::Build(bad, icp); }, ErrorCode::kInvalidArgument,
              "point 7 has a NaN or infinite coordinate");
  // Built for ICP it has no covariances; GICP, or GICP with other neighbours, is refused.
  const auto for_icp = FineSource::Build(cloud_, icp);
  ExpectError([&] { RefineAlignment(*for_icp, *target_, identity, FineSettings{}); },
              ErrorCode::kInvalidArgument,
              "built for icp with 20 covariance neighbours, not for gicp");
  const auto for_gicp = FineSource::Build(cloud_, FineSettings{});
  FineSettings other = FineSettings{};
  other.covariance_neighbors = 10;
  ExpectError([&] { RefineAlignment(*for_gicp, *target_, identity, other); },
              ErrorCode::kInvalidArgument, "not for gicp with 10");
  EXPECT_NO_THROW(RefineAlignment(*for_gicp, *target_, identity, icp));
  Points huge = cloud_;
  huge(0, 3) = 3e38f;
  const auto prepared = FineSource::Build(huge, FineSettings{});
  Eigen::Matrix4f shift = identity;
  shift(0, 3) = 1e38f;
  ExpectError([&] { RefineAlignment(*prepared, *target_, shift, FineSettings{}); },
              ErrorCode::kInvalidArgument, "point 3 overflows float");
}

TEST_F(FineValidation, RejectsNonRigidOrNonFiniteInitialGuesses) {
  Eigen::Matrix4f initial = Eigen::Matrix4f::Identity();
  initial(0, 0) = 2.0f;
  ExpectError([&] { RefineAlignment(cloud_, *target_, initial, FineSettings{}); },
              ErrorCode::kInvalidArgument, "not a rigid transform");
  initial = -Eigen::Matrix4f::Identity();
  initial(3, 3) = 1.0f;  // a reflection
  ExpectError([&] { RefineAlignment(cloud_, *target_, initial, FineSettings{}); },
              ErrorCode::kInvalidArgument, "not a rigid transform");
  initial = Eigen::Matrix4f::Identity();
  initial(1, 3) = kNaN;
  ExpectError([&] { RefineAlignment(cloud_, *target_, initial, FineSettings{}); },
              ErrorCode::kInvalidArgument, "initial transform has a NaN");
}

TEST_F(FineValidation, RejectsSettingsOutOfRange) {
  const auto expect_bad = [&](const std::function<void(FineSettings&)>& spoil,
                              const std::string& field) {
    FineSettings settings;
    spoil(settings);
    ExpectError([&] { RefineAlignment(cloud_, *target_, Eigen::Matrix4f::Identity(), settings); },
                ErrorCode::kInvalidArgument, field);
    ExpectError([&] { FineTarget::Build(cloud_, settings); }, ErrorCode::kInvalidArgument, field);
  };
  expect_bad([](FineSettings& s) { s.max_correspondence_distance = 0.0; },
             "max_correspondence_distance");
  expect_bad([](FineSettings& s) { s.max_correspondence_distance = std::nan(""); },
             "max_correspondence_distance");
  expect_bad([](FineSettings& s) { s.max_iterations = 0; }, "max_iterations");
  expect_bad([](FineSettings& s) { s.transformation_epsilon = -1.0; }, "transformation_epsilon");
  expect_bad([](FineSettings& s) { s.rotation_epsilon = 0.0; }, "rotation_epsilon");
  expect_bad([](FineSettings& s) { s.euclidean_fitness_epsilon = std::nan(""); },
             "euclidean_fitness_epsilon");
  expect_bad([](FineSettings& s) { s.covariance_neighbors = 2; }, "covariance_neighbors");
  expect_bad([](FineSettings& s) { s.method = static_cast<FineMethod>(7); }, "method");
  expect_bad([](FineSettings& s) { s.gicp_solver = static_cast<GicpSolver>(5); }, "gicp_solver");
}

TEST_F(FineValidation, BuildRejectsEmptySmallAndNonFiniteTargets) {
  ExpectError([] { FineTarget::Build(Points(3, 0), FineSettings{}); }, ErrorCode::kInvalidArgument,
              "target cloud: needs at least 20 points, got 0");
  ExpectError([&] { FineTarget::Build(cloud_.leftCols(5), FineSettings{}); },
              ErrorCode::kInvalidArgument, "got 5");
  Points bad = cloud_;
  bad(2, 0) = kNaN;
  ExpectError([&] { FineTarget::Build(bad, FineSettings{}); }, ErrorCode::kInvalidArgument,
              "point 0 has a NaN");
}

TEST(FineMethodNames, UnknownNameIsRejected) {
  ExpectError([] { FineMethodFromString("GICP "); }, ErrorCode::kInvalidArgument,
              "unknown value 'GICP '");
}

}  // namespace
}  // namespace r3pm
