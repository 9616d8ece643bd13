#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "r3pm/common/error.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/shape_pool.h"

namespace r3pm {
namespace {

const PoolShape& Part() {
  static const PoolShape shape = [] {
    ShapePoolSettings s;
    s.surface_points = 4096;
    s.part_resolution = 32;
    ShapePool pool(s);
    pool.AddGeneratedParts(5, 1);  // a random part, normalized by the pool
    return pool.shapes()[0];
  }();
  return shape;
}

Points Apply(const Eigen::Matrix4d& t, const Points& p) {
  return (t.topLeftCorner<3, 3>().cast<float>() * p).colwise() +
         t.topRightCorner<3, 1>().cast<float>();
}

class PairProtocolTest : public ::testing::TestWithParam<PairProtocol> {};

TEST_P(PairProtocolTest, SameSeedGivesTheSamePairBitForBit) {
  PairSettings s;
  s.protocol = GetParam();
  const RegistrationPair a = MakePair(Part().view(), s, 17);
  const RegistrationPair b = MakePair(Part().view(), s, 17);
  const RegistrationPair c = MakePair(Part().view(), s, 18);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.target, b.target);
  EXPECT_EQ(a.source_to_target, b.source_to_target);
  EXPECT_NE(a.source_to_target, c.source_to_target);
}

TEST_P(PairProtocolTest, GroundTruthPutsTheSourceOnTheTarget) {
  PairSettings s;
  s.protocol = GetParam();
  const RegistrationPair pair = MakePair(Part().view(), s, 3);
  const Points moved = Apply(pair.source_to_target, pair.source);
  const KdTree tree(pair.target);
  const AlignmentQuality q = EvaluateAlignment(moved, pair.target, tree, 0.05);
  // Partial and scanned pairs only overlap in part, and outliers never match.
  EXPECT_GT(q.fitness, GetParam() == PairProtocol::kP1 ? 0.999 : 0.5);
  const Eigen::Matrix3d r = pair.source_to_target.topLeftCorner<3, 3>();
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LE(pair.rotation_deg, 180.0);
}

INSTANTIATE_TEST_SUITE_P(Protocols, PairProtocolTest,
                         ::testing::Values(PairProtocol::kP1, PairProtocol::kP1Partial,
                                           PairProtocol::kP2, PairProtocol::kP4),
                         [](const auto& param_info) {
                           std::string n = ToString(param_info.param);
                           for (auto& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

TEST(PairGeneratorTest, P1IsAnExactTransformedCopy) {
  PairSettings s;
  const RegistrationPair pair = MakePair(Part().view(), s, 9);
  ASSERT_EQ(pair.source.cols(), 2000);
  ASSERT_EQ(pair.target.cols(), 2000);
  const Points back = Apply(pair.source_to_target, pair.source);
  EXPECT_LT((back - pair.target).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(PairGeneratorTest, P1AnglesAreIntegerDegreesWithinRange) {
  PairSettings s;
  s.max_rotation_deg = 45;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    const RegistrationPair pair = MakePair(Part().view(), s, seed);
    // Three angles of at most 45 deg compose to at most 45 * sqrt(3).
    EXPECT_LE(pair.rotation_deg, 45.0 * std::sqrt(3.0) + 1e-9);
    const double largest_shift = pair.source_to_target.topRightCorner<3, 1>().cwiseAbs().maxCoeff();
    EXPECT_LE(largest_shift, 0.5 * std::sqrt(3.0) + 1e-9);
  }
}

TEST(PairGeneratorTest, PartialPairsAreCroppedAndNoisy) {
  PairSettings s;
  s.protocol = PairProtocol::kP1Partial;
  s.source_points = s.target_points = 1024;
  const RegistrationPair pair = MakePair(Part().view(), s, 4);
  EXPECT_EQ(pair.source.cols(), 1024);
  EXPECT_EQ(pair.target.cols(), 1024);
  // The target is a crop: its centroid is off the shape's centroid.
  EXPECT_GT(pair.target.rowwise().mean().norm(), 0.02);
}

TEST(PairGeneratorTest, BadSettingsAreRejected) {
  PairSettings s;
  s.crop_keep = 1.5;
  EXPECT_THROW(MakePair(Part().view(), s, 0), Error);
  s = {};
  s.max_rotation_deg = std::nan("");
  EXPECT_THROW(MakePair(Part().view(), s, 0), Error);
  s = {};
  s.protocol = PairProtocol::kP2;
  PairShape no_mesh{nullptr, &Part().surface};
  EXPECT_THAT([&] { MakePair(no_mesh, s, 0); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("mesh")));
  EXPECT_THROW(PairProtocolFromString("p9"), Error);
}

TEST(ShapePoolTest, GeneratedPartsAreNormalizedAndDistinct) {
  ShapePoolSettings s;
  s.surface_points = 1024;
  s.part_resolution = 24;
  ShapePool pool(s);
  pool.AddGeneratedParts(100, 3);
  ASSERT_EQ(pool.size(), 3u);
  for (const auto& shape : pool.shapes()) {
    EXPECT_NEAR(shape.surface.colwise().norm().maxCoeff(), 1.0, 1e-4);
    EXPECT_LT(shape.surface.rowwise().mean().norm(), 1e-4);
    EXPECT_FALSE(shape.mesh.empty());
  }
  EXPECT_NE(pool.shapes()[0].surface, pool.shapes()[1].surface);
}

}  // namespace
}  // namespace r3pm
