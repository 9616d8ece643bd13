// Global pose hypotheses: consensus over descriptor matches finds a pose far
// outside any local basin, even when most matches are wrong; bad input is refused.

#include "r3pm/net/context_hypotheses.h"

#include <gtest/gtest.h>

#include <limits>

#include "net_test_support.h"
#include "r3pm/common/error.h"
#include "r3pm/common/random.h"

namespace r3pm {
namespace {

using testing::Rotation;
using testing::RotationErrorDegrees;
using testing::SmoothCloud;

struct Scene {
  Points cad, source;
  Eigen::MatrixXf cad_descriptors, source_descriptors;
  Eigen::Matrix3f rotation;
  Eigen::Vector3f translation;
};

// A CAD cloud with a random descriptor per point, and a partial source: its
// first `kept` points, turned by `degrees`, shifted and in another order. Each
// source point carries its CAD point's descriptor (slightly perturbed) with
// probability `right`, else a random one, so about 1 - right of the matches are wrong.
Scene MakeScene(double degrees, double right, uint64_t seed, Eigen::Index points = 400,
                Eigen::Index kept = 280) {
  constexpr Eigen::Index kDim = 16;
  Rng rng(seed);
  Scene s;
  s.cad = SmoothCloud(points, seed);
  s.cad_descriptors.resize(kDim, points);
  for (Eigen::Index j = 0; j < points; ++j)
    for (Eigen::Index d = 0; d < kDim; ++d)
      s.cad_descriptors(d, j) = static_cast<float>(rng.Uniform(-1, 1));
  s.rotation = Rotation(degrees, {0.2, -0.9, 0.4});
  s.translation = {0.3f, -0.1f, 0.2f};
  // source = R^T (cad - t): the pose to find maps source onto CAD by (R, t).
  s.source.resize(3, kept);
  s.source_descriptors.resize(kDim, kept);
  for (Eigen::Index k = 0; k < kept; ++k) {
    const Eigen::Index j = (k * 7 + 3) % kept;  // another order
    s.source.col(k) = s.rotation.transpose() * (s.cad.col(j) - s.translation);
    const bool keeps = rng.Uniform() < right;
    for (Eigen::Index d = 0; d < kDim; ++d)
      s.source_descriptors(d, k) =
          keeps ? s.cad_descriptors(d, j) + static_cast<float>(rng.Normal(0, 0.02))
                : static_cast<float>(rng.Uniform(-1, 1));
  }
  return s;
}

void ExpectPose(const PoseHypothesis& h, const Scene& s, double max_deg, float max_shift) {
  EXPECT_LT(RotationErrorDegrees(h.transform.topLeftCorner<3, 3>(), s.rotation), max_deg);
  EXPECT_LT((h.transform.topRightCorner<3, 1>() - s.translation).norm(), max_shift);
}

TEST(ContextHypotheses, FindAPoseFarOutsideAnyLocalBasinWhenMostMatchesAreWrong) {
  for (const double degrees : {40.0, 120.0, 175.0}) {
    // 30 % of the source points keep their descriptor; with the CAD points the
    // source lacks, about three matches in four are wrong.
    const Scene s = MakeScene(degrees, 0.3, 11);
    const std::vector<PoseHypothesis> found =
        ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors);
    ASSERT_FALSE(found.empty()) << degrees;
    ExpectPose(found.front(), s, 1.0, 0.02f);
    EXPECT_GE(found.front().inliers, 10) << degrees;
  }
}

TEST(ContextHypotheses, AreDistinctAndBestSupportedFirst) {
  const Scene s = MakeScene(90.0, 0.5, 5);
  ContextHypothesisOptions o;
  o.max_hypotheses = 6;
  const std::vector<PoseHypothesis> found =
      ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o);
  ASSERT_GE(found.size(), 2u);
  ASSERT_LE(found.size(), 6u);
  for (size_t i = 1; i < found.size(); ++i) {
    EXPECT_LE(found[i].inliers, found[i - 1].inliers);
    EXPECT_GT(RotationErrorDegrees(found[i].transform.topLeftCorner<3, 3>(),
                                   found[0].transform.topLeftCorner<3, 3>()) +
                  100.0 * (found[i].transform.topRightCorner<3, 1>() -
                           found[0].transform.topRightCorner<3, 1>())
                              .norm(),
              1.0)
        << "hypothesis " << i << " repeats the first";
  }
}

TEST(ContextHypotheses, AreDeterministicForASeed) {
  const Scene s = MakeScene(150.0, 0.3, 3);
  ContextHypothesisOptions o;
  o.seed = 42;
  const auto a = ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o);
  const auto b = ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].inliers, b[i].inliers);
    EXPECT_TRUE(a[i].transform == b[i].transform);
  }
  o.seed = 43;  // another draw finds the same pose
  ExpectPose(ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o).front(),
             s, 1.0, 0.02f);
}

TEST(ContextHypotheses, TooFewSamplesFindNothingRatherThanGuess) {
  // Every sample pre-rejected: all edges shorter than min_edge.
  const Scene s = MakeScene(30.0, 1.0, 2);
  ContextHypothesisOptions o;
  o.min_edge = 10.0f;
  EXPECT_TRUE(
      ContextHypotheses(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o).empty());
}

TEST(ContextHypotheses, BadInputIsRefusedWithItsReason) {
  const Scene s = MakeScene(30.0, 1.0, 4);
  const auto call = [&](const Points& src, const Eigen::MatrixXf& sd, const Points& cad,
                        const Eigen::MatrixXf& cd, const ContextHypothesisOptions& o = {}) {
    return ContextHypotheses(src, sd, cad, cd, o);
  };
  const auto expect_invalid = [](const auto& f, const std::string& what) {
    try {
      f();
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << what;
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_invalid(
      [&] {
        call(s.source.leftCols(2), s.source_descriptors.leftCols(2), s.cad, s.cad_descriptors);
      },
      "at least 3");
  expect_invalid(
      [&] { call(s.source, s.source_descriptors.leftCols(10), s.cad, s.cad_descriptors); },
      "descriptors are");
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, s.cad_descriptors.topRows(8)); },
                 "rows");
  Points nan_source = s.source;
  nan_source(1, 5) = std::numeric_limits<float>::quiet_NaN();
  expect_invalid([&] { call(nan_source, s.source_descriptors, s.cad, s.cad_descriptors); },
                 "not finite");
  Eigen::MatrixXf inf_descriptors = s.cad_descriptors;
  inf_descriptors(0, 0) = std::numeric_limits<float>::infinity();
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, inf_descriptors); },
                 "not finite");
  ContextHypothesisOptions o;
  o.iterations = 0;
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o); },
                 "iterations");
  o = {};
  o.max_hypotheses = 0;
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o); },
                 "max_hypotheses");
  o = {};
  o.inlier_distance = std::numeric_limits<float>::quiet_NaN();
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o); },
                 "inlier_distance");
  o = {};
  o.edge_similarity = 1.5f;
  expect_invalid([&] { call(s.source, s.source_descriptors, s.cad, s.cad_descriptors, o); },
                 "edge_similarity");
}

}  // namespace
}  // namespace r3pm
