#include "r3pm/geometry/point_pair_votes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <limits>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"
#include "support/box_mesh.h"

namespace r3pm {
namespace {

// An L of two blocks (no symmetry but the mirror, which a rotation cannot
// make), scaled into the unit sphere like a normalized CAD model.
PointCloud LPart(Eigen::Index n, uint64_t seed) {
  const TriangleMesh foot = testing::BoxSpanning({-0.8f, -0.5f, -0.3f}, {0.8f, -0.1f, 0.3f});
  const TriangleMesh leg = testing::BoxSpanning({-0.8f, -0.1f, -0.3f}, {-0.4f, 0.7f, 0.3f});
  const PointCloud a = SampleSurfaceUniform(foot, n * 3 / 5, seed);
  const PointCloud b = SampleSurfaceUniform(leg, n - n * 3 / 5, seed + 1);
  PointCloud part;
  part.points.resize(3, n);
  part.normals.resize(3, n);
  part.points << a.points, b.points;
  part.normals << a.normals, b.normals;
  return part;
}

double DegreesApart(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
  const double c =
      std::clamp((static_cast<double>((a.transpose() * b).trace()) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

struct View {
  Points scan;             // scan frame
  Eigen::Vector3f sensor;  // scan frame
  Eigen::Matrix4f truth;   // scan -> part
};

// The side of the part facing a sensor 3 units away along `look`, moved by
// the inverse of a turn of `degrees` about `axis` (the scan frame).
View SeenFrom(const PointCloud& part, const Eigen::Vector3f& look, double degrees,
              const Eigen::Vector3f& axis) {
  const Eigen::Vector3f sensor = 3.0f * look.normalized();
  std::vector<Eigen::Index> seen;
  for (Eigen::Index i = 0; i < part.size(); ++i)
    if (part.normals.col(i).dot(sensor - part.points.col(i)) > 0.2f) seen.push_back(i);
  const Eigen::Matrix3f r =
      Eigen::AngleAxisf(static_cast<float>(degrees * std::numbers::pi / 180), axis.normalized())
          .toRotationMatrix();
  const Eigen::Vector3f t(0.3f, -0.2f, 0.5f);
  View view;
  view.truth = Eigen::Matrix4f::Identity();
  view.truth.topLeftCorner<3, 3>() = r;
  view.truth.topRightCorner<3, 1>() = t;
  // scan = r^T (part - t)
  view.scan.resize(3, static_cast<Eigen::Index>(seen.size()));
  for (size_t i = 0; i < seen.size(); ++i)
    view.scan.col(static_cast<Eigen::Index>(i)) = r.transpose() * (part.points.col(seen[i]) - t);
  view.sensor = r.transpose() * (sensor - t);
  return view;
}

// The rank of the first vote within 8° and 0.05 of the truth, or -1.
int RankOfTruth(const std::vector<PoseVote>& votes, const View& view) {
  const Eigen::Vector3f centre = view.scan.rowwise().mean();
  const Eigen::Vector3f there =
      view.truth.topLeftCorner<3, 3>() * centre + view.truth.topRightCorner<3, 1>();
  for (size_t k = 0; k < votes.size(); ++k) {
    const Eigen::Matrix4f& p = votes[k].pose;
    const Eigen::Vector3f placed = p.topLeftCorner<3, 3>() * centre + p.topRightCorner<3, 1>();
    if (DegreesApart(p.topLeftCorner<3, 3>(), view.truth.topLeftCorner<3, 3>()) < 8 &&
        (placed - there).norm() < 0.05f)
      return static_cast<int>(k);
  }
  return -1;
}

std::vector<PoseVote> VotesFor(const PointPairModel& model, const View& view) {
  const std::vector<Eigen::Index> picked = FarthestPointIndices(view.scan, 300, 7);
  Points scene(3, static_cast<Eigen::Index>(picked.size()));
  for (size_t i = 0; i < picked.size(); ++i)
    scene.col(static_cast<Eigen::Index>(i)) = view.scan.col(picked[i]);
  const Normals normals = NormalsFacing(KdTree(view.scan), scene, view.sensor, false);
  return model.Vote(scene, normals, {});
}

TEST(PointPairVotes, FindAOneSidedViewAtAnyTurn) {
  const PointCloud part = LPart(4000, 1);
  const PointPairModel model(part.points, part.normals, {});
  const struct {
    Eigen::Vector3f look, axis;
    double degrees;
  } cases[] = {
      {{1, 0.6f, 0.8f}, {0.3f, 1, -0.2f}, 20},    {{-0.5f, 1, 0.7f}, {1, 0, 0}, 90},
      {{0.2f, -1, 0.9f}, {0.1f, 0.2f, 1}, 135},   {{1, 1, -0.6f}, {-0.6f, 0.4f, 0.7f}, 180},
      {{-1, -0.3f, 0.5f}, {0.5f, -1, 0.2f}, 165}, {{0.4f, 0.8f, 1}, {1, 1, 1}, 60},
  };
  for (const auto& c : cases) {
    const View view = SeenFrom(part, c.look, c.degrees, c.axis);
    ASSERT_GT(view.scan.cols(), 500);
    const int rank = RankOfTruth(VotesFor(model, view), view);
    EXPECT_GE(rank, 0) << "turn " << c.degrees;
    EXPECT_LT(rank, 3) << "turn " << c.degrees;
  }
}

TEST(PointPairVotes, VotesAreDeterministic) {
  const PointCloud part = LPart(2000, 3);
  const PointPairModel model(part.points, part.normals, {});
  const View view = SeenFrom(part, {1, 0.5f, 1}, 120, {0, 1, 1});
  const std::vector<PoseVote> a = VotesFor(model, view), b = VotesFor(model, view);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].votes, b[k].votes);
    EXPECT_TRUE(a[k].pose.isApprox(b[k].pose));
  }
}

TEST(PointPairVotes, NormalsWithoutAViewpointAgreeUpToOneSign) {
  // The L seen from one side (two faces of the foot, the leg's end and side):
  // fitted normals turned to agree along the neighbour graph share one sign.
  const PointCloud part = LPart(6000, 11);
  const Eigen::Vector3f sensor(2, 2.4f, 3);
  std::vector<Eigen::Index> seen;
  for (Eigen::Index i = 0; i < part.size(); ++i)
    if (part.normals.col(i).dot(sensor - part.points.col(i)) > 0.2f) seen.push_back(i);
  const PointCloud view = Select(part, seen);
  const std::vector<Eigen::Index> picked = FarthestPointIndices(view.points, 300, 2);
  const PointCloud scene = Select(view, picked);
  const Normals normals = ConsistentNormals(KdTree(view.points), scene.points);
  int agree = 0;
  for (Eigen::Index i = 0; i < scene.size(); ++i)
    agree += normals.col(i).dot(scene.normals.col(i)) > 0;
  const double share = static_cast<double>(std::max<Eigen::Index>(agree, scene.size() - agree)) /
                       static_cast<double>(scene.size());
  EXPECT_GT(share, 0.95) << agree << " of " << scene.size();
  for (Eigen::Index i = 0; i < normals.cols(); ++i) EXPECT_NEAR(normals.col(i).norm(), 1.0f, 1e-4f);
}

TEST(PointPairVotes, TooFewScanPointsGiveNoPoses) {
  const PointCloud part = LPart(1000, 5);
  const PointPairModel model(part.points, part.normals, {});
  const Points few = part.points.leftCols(5);
  EXPECT_TRUE(model.Vote(few, part.normals.leftCols(5), {}).empty());
  EXPECT_TRUE(PointPairModel().Vote(part.points, part.normals, {}).empty());
}

TEST(PointPairVotes, BadPartsAreRejectedNamingTheProblem) {
  const PointCloud part = LPart(1000, 5);
  const auto fails = [](const Points& p, const Normals& n, const std::string& what) {
    try {
      PointPairModel model(p, n, {});
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails(part.points, part.normals.leftCols(10), "differ in number");
  fails(part.points.leftCols(4), part.normals.leftCols(4), "at least 8");
  Points nan = part.points;
  nan(1, 7) = std::numeric_limits<float>::quiet_NaN();
  fails(nan, part.normals, "not finite");
  const Points one = Points::Ones(3, 100);
  fails(one, part.normals.leftCols(100), "one point");
}

}  // namespace
}  // namespace r3pm
