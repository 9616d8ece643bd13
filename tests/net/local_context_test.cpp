// Local context: pair features that no rigid motion changes, the neighbourhood
// rule, and the network branch built on them.

#include "r3pm/net/local_context.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "net_test_support.h"
#include "r3pm/common/error.h"
#include "r3pm/net/r3pm_net.h"

namespace r3pm {
namespace {

using testing::SmallContextArchitecture;
using testing::SmoothCloud;

Points Moved(const Points& p, const Eigen::Matrix3f& r, const Eigen::Vector3f& t) {
  return (r * p).colwise() + t;
}

Eigen::Matrix3f SomeRotation() {
  return (Eigen::AngleAxisf(2.1f, Eigen::Vector3f(0.3f, -0.8f, 0.5f).normalized()))
      .toRotationMatrix();
}

TEST(LocalPairFeatures, LayoutIsFiveChannelsPerNeighbourPointMajor) {
  const Points cloud = SmoothCloud(300, 1);
  const Eigen::MatrixXf f = LocalPairFeatures(cloud, 8, 0.3f);
  ASSERT_EQ(f.rows(), kLocalPairInputs);
  ASSERT_EQ(f.cols(), 300 * 8);
  for (Eigen::Index c = 0; c < 300; ++c) {
    // Neighbour 0 is the point itself: zero distance and no direction.
    EXPECT_EQ(f(0, c * 8), 0.0f);
    EXPECT_EQ(f(1, c * 8), 0.0f);
    EXPECT_NEAR(f(3, c * 8), 1.0f, 1e-5f);  // its normal against itself
  }
  EXPECT_GE(f.row(0).minCoeff(), 0.0f);
  EXPECT_LE(f.row(0).maxCoeff(), 1.0f + 1e-6f);  // inside the ball
  EXPECT_LE(f.bottomRows(4).maxCoeff(), 1.0f + 1e-5f);
  EXPECT_GT(f.row(0).maxCoeff(), 0.5f);  // neighbours spread out to the ball's edge
}

TEST(LocalPairFeatures, NoRigidMotionChangesThem) {
  const Points cloud = SmoothCloud(400, 2);
  const Eigen::MatrixXf a = LocalPairFeatures(cloud, 12, 0.25f);
  const Eigen::MatrixXf b =
      LocalPairFeatures(Moved(cloud, SomeRotation(), {0.4f, -0.2f, 0.7f}), 12, 0.25f);
  ASSERT_EQ(a.cols(), b.cols());
  // Float rounding can swap two neighbours at equal distance rank; compare sorted
  // per point would hide that, so require almost every feature to agree exactly.
  Eigen::Index differ = 0;
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    if ((a.col(j) - b.col(j)).cwiseAbs().maxCoeff() > 1e-3f) ++differ;
  EXPECT_LT(differ, a.cols() / 100) << differ << " of " << a.cols() << " pair features changed";
}

TEST(LocalPairFeatures, APlaneHasNormalsAcrossEveryDirectionAndNoCurvature) {
  Rng rng(3);
  Points plane(3, 500);
  for (Eigen::Index j = 0; j < plane.cols(); ++j)
    plane.col(j) << static_cast<float>(rng.Uniform(-1, 1)), static_cast<float>(rng.Uniform(-1, 1)),
        0.0f;
  const Eigen::MatrixXf f = LocalPairFeatures(Moved(plane, SomeRotation(), {1, 2, 3}), 10, 0.3f);
  EXPECT_LT(f.row(1).cwiseAbs().maxCoeff(), 1e-3f);  // d lies in the plane
  EXPECT_LT(f.row(2).cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_GT(f.row(3).minCoeff(), 1.0f - 1e-4f);  // parallel normals
  EXPECT_LT(f.row(4).maxCoeff(), 1e-5f);         // flat
}

TEST(LocalPairFeatures, AnIsolatedPointRepeatsItself) {
  Points cloud = SmoothCloud(100, 4) * 0.5f;
  cloud.col(7) << 5.0f, 5.0f, 5.0f;  // far outside everyone's ball
  const Eigen::MatrixXf f = LocalPairFeatures(cloud, 6, 0.2f);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(f(0, 7 * 6 + i), 0.0f);
    EXPECT_EQ(f(3, 7 * 6 + i), 0.0f);  // no normal from a single point
  }
}

TEST(LocalPairFeatures, BadInputIsRejectedWithTheReason) {
  auto expect_error = [](const Points& p, int k, float r, const std::string& what) {
    try {
      LocalPairFeatures(p, k, r);
      ADD_FAILURE() << "accepted " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  const Points cloud = SmoothCloud(50, 5);
  expect_error(Points(3, 0), 4, 0.2f, "empty");
  Points nan = cloud;
  nan(1, 3) = std::numeric_limits<float>::quiet_NaN();
  expect_error(nan, 4, 0.2f, "non-finite");
  expect_error(cloud, 0, 0.2f, "neighbors");
  expect_error(cloud, 4, 0.0f, "radius");
  expect_error(cloud, 4, std::numeric_limits<float>::infinity(), "radius");
}

TEST(LocalContextNet, DescriptorRowsAfterPhiAreRotationInvariant) {
  const Architecture arch = SmallContextArchitecture();
  const R3pmNet net(RandomWeights(arch, 7));
  const Points cloud = SmoothCloud(256, 6);
  const Eigen::MatrixXf a = net.Features(cloud),
                        b = net.Features(Moved(cloud, SomeRotation(), {0.1f, 0.2f, 0.3f}));
  ASSERT_EQ(a.rows(), arch.feature_dim());
  ASSERT_EQ(a.rows(), 32 + 24);
  const Eigen::MatrixXf la = a.bottomRows(24), lb = b.bottomRows(24);
  EXPECT_LT((la - lb).norm() / la.norm(), 2e-2);
  // phi's rows see coordinates and do change.
  EXPECT_GT((a.topRows(32) - b.topRows(32)).norm() / a.topRows(32).norm(), 0.1);
  // Threads do not change the result.
  EXPECT_EQ((net.Features(cloud, 2) - a).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(LocalContextNet, RegistersWithTheCadFeaturesOfTheSameNetwork) {
  const R3pmNet net(RandomWeights(SmallContextArchitecture(), 8));
  const Points cad = SmoothCloud(300, 9);
  const Points source = Moved(cad.leftCols(200), SomeRotation().transpose(), {0.05f, 0.0f, -0.05f});
  NetWorkspace ws;
  const CoarseResult r = net.Register(source, cad, net.Features(cad), 3, ws, 2);
  ASSERT_EQ(r.iterations.size(), 3u);
  EXPECT_TRUE(r.transform.allFinite());
  // CAD features of the paper's width are refused, naming both shapes.
  const R3pmNet paper(RandomWeights(testing::SmallArchitecture(), 8));
  EXPECT_THROW(net.Register(source, cad, paper.Features(cad), 3, ws, 1), Error);
}

}  // namespace
}  // namespace r3pm
