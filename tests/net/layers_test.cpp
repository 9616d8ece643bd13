#include "r3pm/net/layers.h"

#include <gtest/gtest.h>

#include <cmath>

namespace r3pm {
namespace {

// 4 channels x 2 points, 2 groups. Group 0 holds {1,2,3,4}: mean 2.5, variance
// 1.25; group 1 holds {10,10,10,14}: mean 11, variance 3 (biased, as torch).
struct HandExample {
  Eigen::MatrixXf x{{1, 2}, {3, 4}, {10, 10}, {10, 14}};
  GroupNormLayer norm{2, Eigen::Vector4f(1, 2, 1, -1), Eigen::Vector4f(0, 1, 0.5f, 0)};
};

TEST(GroupNorm, MatchesHandComputedExample) {
  HandExample ex;
  ApplyGroupNorm(ex.norm, ex.x, /*relu=*/false, 1);
  const Eigen::MatrixXf expected{{-1.3416354f, -0.4472118f},
                                 {1.8944236f, 3.6832708f},
                                 {-0.0773493f, -0.0773493f},
                                 {0.5773493f, -1.7320479f}};
  EXPECT_TRUE(ex.x.isApprox(expected, 1e-6f)) << ex.x;
}

TEST(GroupNorm, FoldedReluClampsNegativeOutputs) {
  HandExample ex;
  ApplyGroupNorm(ex.norm, ex.x, /*relu=*/true, 2);
  const Eigen::MatrixXf expected{{0, 0}, {1.8944236f, 3.6832708f}, {0, 0}, {0.5773493f, 0}};
  EXPECT_TRUE(ex.x.isApprox(expected, 1e-6f)) << ex.x;
}

TEST(GroupNorm, SingleColumnNormalizesEachGroupOfChannels) {
  // The ParamNet head applies GroupNorm to one pooled vector.
  Eigen::MatrixXf v(4, 1);
  v << 1, 3, 5, 9;
  const GroupNormLayer norm{2, Eigen::Vector4f::Ones(), Eigen::Vector4f::Zero()};
  ApplyGroupNorm(norm, v, false, 1);
  const float a = 1.0f / std::sqrt(1.0f + 1e-5f), b = 2.0f / std::sqrt(4.0f + 1e-5f);
  EXPECT_TRUE(v.isApprox(Eigen::Vector4f(-a, a, -b, b), 1e-6f)) << v;
}

TEST(Linear, AddsBiasAndAppliesRelu) {
  LinearLayer layer{Eigen::MatrixXf{{1, -1}, {2, 0.5f}}, Eigen::Vector2f(0.5f, -10)};
  const Eigen::MatrixXf in{{1, 3}, {2, -1}};
  Eigen::MatrixXf out(2, 2);
  ApplyLinear(layer, in, out, /*relu=*/false, 1);
  EXPECT_TRUE(out.isApprox(Eigen::MatrixXf{{-0.5f, 4.5f}, {-7.0f, -4.5f}})) << out;
  ApplyLinear(layer, in, out, /*relu=*/true, 2);
  EXPECT_TRUE(out.isApprox(Eigen::MatrixXf{{0, 4.5f}, {0, 0}})) << out;
}

TEST(Softplus, MatchesTorchIncludingItsLinearTail) {
  EXPECT_NEAR(Softplus(0.0f), std::log(2.0f), 1e-7f);
  EXPECT_NEAR(Softplus(-3.0f), std::log1p(std::exp(-3.0f)), 1e-7f);
  EXPECT_EQ(Softplus(25.0f), 25.0f);
  EXPECT_GT(Softplus(-100.0f), -1e-30f);
}

}  // namespace
}  // namespace r3pm
