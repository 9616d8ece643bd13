#include "r3pm/net/kabsch.h"

#include <gtest/gtest.h>

#include <limits>

#include "net_test_support.h"
#include "r3pm/common/error.h"

namespace r3pm {
namespace {

using testing::RandomPoints;
using testing::Rotation;

Points Apply(const Eigen::Matrix3f& r, const Eigen::Vector3f& t, const Points& x) {
  return (r * x).colwise() + t;
}

void ExpectTransform(const Eigen::Matrix4f& got, const Eigen::Matrix3f& r, const Eigen::Vector3f& t,
                     float tol) {
  const Eigen::Matrix3f rotation = got.topLeftCorner<3, 3>();
  const Eigen::Vector3f translation = got.topRightCorner<3, 1>();
  EXPECT_TRUE(rotation.isApprox(r, tol)) << got;
  EXPECT_LT((translation - t).norm(), tol) << got;
  EXPECT_NEAR(rotation.determinant(), 1.0f, tol);
}

TEST(WeightedKabsch, RecoversRigidTransformWithUniformWeights) {
  const Points x = RandomPoints(60, 1);
  const Eigen::Matrix3f r = Rotation(40.0, {1, 2, 3});
  const Eigen::Vector3f t(0.3f, -0.2f, 0.1f);
  ExpectTransform(WeightedKabsch(x, Apply(r, t, x), Eigen::VectorXf::Ones(60)), r, t, 1e-5f);
}

TEST(WeightedKabsch, OutliersWithZeroWeightDoNotMatter) {
  const Points x = RandomPoints(50, 2);
  const Eigen::Matrix3f r = Rotation(170.0, {0, 1, -1});
  const Eigen::Vector3f t(-0.5f, 0.25f, 0.75f);
  Points y = Apply(r, t, x);
  Eigen::VectorXf w(50);
  Rng rng(3);
  for (int j = 0; j < 50; ++j) w(j) = static_cast<float>(rng.Uniform(0.1, 1.0));
  const Points garbage = RandomPoints(20, 4, 5.0);
  y.rightCols(20) = garbage;
  w.tail(20).setZero();
  ExpectTransform(WeightedKabsch(x, y, w), r, t, 1e-5f);
}

TEST(WeightedKabsch, PlanarPointsGetARotationNotAReflection) {
  // Coplanar points leave one singular value at zero, where V U^T can come out
  // as a reflection; the fix must still return the true rotation.
  Points x = RandomPoints(40, 5);
  x.row(2).setZero();
  const Eigen::Matrix3f r = Rotation(60.0, {1, -1, 0.5});
  const Eigen::Vector3f t(0.1f, 0.2f, 0.3f);
  ExpectTransform(WeightedKabsch(x, Apply(r, t, x), Eigen::VectorXf::Ones(40)), r, t, 1e-5f);
}

TEST(WeightedKabsch, MirroredTargetsStillGiveAProperRotation) {
  const Points x = RandomPoints(30, 6);
  const Points mirrored = Eigen::Vector3f(1, 1, -1).asDiagonal() * x;
  const Eigen::Matrix3f r =
      WeightedKabsch(x, mirrored, Eigen::VectorXf::Ones(30)).topLeftCorner<3, 3>();
  EXPECT_NEAR(r.determinant(), 1.0f, 1e-5f);
  EXPECT_TRUE((r * r.transpose()).isIdentity(1e-5f));
}

void ExpectRejected(const Points& x, const Points& y, const Eigen::VectorXf& w,
                    const std::string& why) {
  try {
    WeightedKabsch(x, y, w);
    FAIL() << "accepted weights that should be rejected: " << why;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
    EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
  }
}

TEST(WeightedKabsch, RejectsDegenerateWeights) {
  const Points x = RandomPoints(10, 7);
  const Points y = x;
  ExpectRejected(x, y, Eigen::VectorXf::Zero(10), "nothing matched");
  ExpectRejected(x, y, Eigen::VectorXf::Constant(10, 1e-6f), "nothing matched");
  Eigen::VectorXf two = Eigen::VectorXf::Zero(10);
  two(3) = 1.0f;
  two(7) = 1.0f;
  ExpectRejected(x, y, two, "only 2 points");
  Eigen::VectorXf nan = Eigen::VectorXf::Ones(10);
  nan(4) = std::numeric_limits<float>::quiet_NaN();
  ExpectRejected(x, y, nan, "not finite");
  Eigen::VectorXf negative = Eigen::VectorXf::Ones(10);
  negative(0) = -1.0f;
  ExpectRejected(x, y, negative, "negative");
  ExpectRejected(x, y, Eigen::VectorXf::Ones(9), "sizes differ");
  Points bad = y;
  bad(1, 2) = std::numeric_limits<float>::infinity();
  ExpectRejected(x, bad, Eigen::VectorXf::Ones(10), "points are not finite");
}

TEST(WeightedKabsch, DegeneracyReportIsEmptyForGoodInput) {
  const Points x = RandomPoints(5, 8);
  EXPECT_EQ(KabschDegeneracy(x, x, Eigen::VectorXf::Ones(5)), "");
}

}  // namespace
}  // namespace r3pm
