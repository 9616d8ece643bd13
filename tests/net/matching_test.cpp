#include "r3pm/net/matching.h"

#include <gtest/gtest.h>

#include <cmath>

#include "net_test_support.h"
#include "r3pm/common/error.h"

namespace r3pm {
namespace {

Eigen::MatrixXf RandomMatrix(Eigen::Index rows, Eigen::Index cols, uint64_t seed, double scale) {
  Rng rng(seed);
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(rng.Uniform(-scale, scale));
  return m;
}

double LogSumExp(const Eigen::VectorXd& v) {
  const double peak = v.maxCoeff();
  return peak + std::log((v.array() - peak).exp().sum());
}

// RPMNet's sinkhorn() written out literally on the padded matrix, in double.
Eigen::MatrixXd ReferenceSinkhorn(const Eigen::MatrixXf& log_alpha, int iterations) {
  const Eigen::Index j = log_alpha.rows(), k = log_alpha.cols();
  Eigen::MatrixXd padded = Eigen::MatrixXd::Zero(j + 1, k + 1);
  padded.topLeftCorner(j, k) = log_alpha.cast<double>();
  for (int it = 0; it < iterations; ++it) {
    for (Eigen::Index r = 0; r < j; ++r)
      padded.row(r).array() -= LogSumExp(padded.row(r).transpose());
    for (Eigen::Index c = 0; c < k; ++c) padded.col(c).array() -= LogSumExp(padded.col(c));
  }
  return padded.topLeftCorner(j, k).array().exp();
}

TEST(Sinkhorn, MatchesRpmNetsPaddedFormulation) {
  const Eigen::MatrixXf log_alpha = RandomMatrix(13, 9, 1, 4.0);
  for (int iterations : {1, 2, 5}) {
    const Eigen::MatrixXf m = Sinkhorn(log_alpha, iterations);
    EXPECT_LT((m.cast<double>() - ReferenceSinkhorn(log_alpha, iterations)).cwiseAbs().maxCoeff(),
              1e-6)
        << iterations << " iterations";
  }
}

TEST(Sinkhorn, HandComputedTwoByTwo) {
  // All-zero 2x2 padded to 3x3 zeros. Rows: each non-slack row minus log 3.
  // Columns: log(1/3 + 1/3 + 1) = log(5/3) off each, so m = (1/3) / (5/3) = 0.2.
  const Eigen::MatrixXf m = Sinkhorn(Eigen::MatrixXf::Zero(2, 2), 1);
  EXPECT_TRUE(m.isApprox(Eigen::MatrixXf::Constant(2, 2, 0.2f), 1e-6f)) << m;
}

TEST(Sinkhorn, RowsAndColumnsSumToAtMostOne) {
  for (auto [rows, cols] : {std::pair{40, 25}, std::pair{25, 40}, std::pair{32, 32}}) {
    const Eigen::MatrixXf m = Sinkhorn(RandomMatrix(rows, cols, 2, 3.0), 5);
    EXPECT_LE(m.rowwise().sum().maxCoeff(), 1.0f + 1e-5f) << rows << "x" << cols;
    EXPECT_LE(m.colwise().sum().maxCoeff(), 1.0f + 1e-5f) << rows << "x" << cols;
    EXPECT_GE(m.minCoeff(), 0.0f);
  }
}

TEST(Sinkhorn, DominantPermutationConvergesToIt) {
  // A strongly dominant permutation: the off-permutation entries vanish at once,
  // while the slack entries (never row- or column-normalized themselves) release
  // their mass only like 1/iterations, so M approaches P slowly but surely.
  const int n = 6;
  const int permutation[n] = {3, 0, 5, 1, 4, 2};
  Eigen::MatrixXf log_alpha = Eigen::MatrixXf::Zero(n, n);
  Eigen::MatrixXf expected = Eigen::MatrixXf::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    log_alpha(j, permutation[j]) = 25.0f;
    expected(j, permutation[j]) = 1.0f;
  }
  const float error_50 = (Sinkhorn(log_alpha, 50) - expected).cwiseAbs().maxCoeff();
  const Eigen::MatrixXf m = Sinkhorn(log_alpha, 1000);
  const float error_1000 = (m - expected).cwiseAbs().maxCoeff();
  EXPECT_LT(error_1000, 2e-3f) << m;
  EXPECT_LT(error_1000, error_50 / 10.0f);
  EXPECT_LT((m.array() * (1.0f - expected.array())).maxCoeff(), 1e-9f) << m;
}

TEST(Sinkhorn, SplitOverThreadsGivesTheSameAssignment) {
  const Eigen::MatrixXf log_alpha = RandomMatrix(300, 280, 3, 5.0);
  const Eigen::MatrixXf one = Sinkhorn(log_alpha, 5, 1);
  const Eigen::MatrixXf two = Sinkhorn(log_alpha, 5, 2);
  EXPECT_LT((one - two).cwiseAbs().maxCoeff(), 1e-6f);
}

TEST(Sinkhorn, HugeLogValuesStayFinite) {
  Eigen::MatrixXf log_alpha = RandomMatrix(8, 8, 4, 1.0);
  log_alpha *= 1e4f;  // exp would overflow without the max shift
  const Eigen::MatrixXf m = Sinkhorn(log_alpha, 5);
  EXPECT_TRUE(m.allFinite());
  EXPECT_LE(m.colwise().sum().maxCoeff(), 1.0f + 1e-5f);
}

TEST(Sinkhorn, MatchesTheReferenceOverAWideRangeOfScales) {
  // As the network produces them: beta * (alpha - distance) from far below the
  // slack's 0 to far above it, rows that match nothing among rows that match
  // one entry sharply, on a matrix large enough that sums round.
  Eigen::MatrixXf log_alpha = RandomMatrix(120, 90, 7, 1.0);
  for (Eigen::Index j = 0; j < log_alpha.rows(); ++j) {
    const float scale = 5.0f + 2.0f * static_cast<float>(j % 40);  // up to 83
    log_alpha.row(j) = scale * (log_alpha.row(j).array() - 0.6f);
  }
  log_alpha.row(3).setConstant(-200.0f);  // a point like no CAD point
  log_alpha(5, 17) = 150.0f;              // one sharp match
  for (int iterations : {1, 5, 20}) {
    const Eigen::MatrixXd reference = ReferenceSinkhorn(log_alpha, iterations);
    const Eigen::MatrixXf m = Sinkhorn(log_alpha, iterations);
    ASSERT_TRUE(m.allFinite()) << iterations << " iterations";
    EXPECT_LT((m.cast<double>() - reference).cwiseAbs().maxCoeff(), 2e-6) << iterations;
    EXPECT_EQ(m.row(3).maxCoeff(), 0.0f) << "an unmatched point keeps no mass";
    EXPECT_NEAR(m(5, 17), reference(5, 17), 1e-6);
  }
}

TEST(Sinkhorn, RefusesZeroIterations) {
  EXPECT_THROW(Sinkhorn(Eigen::MatrixXf::Zero(2, 2), 0), Error);
}

TEST(FeatureAffinity, IsMinusBetaTimesDistanceMinusAlpha) {
  const Eigen::MatrixXf fx = RandomMatrix(7, 5, 5, 1.0), fy = RandomMatrix(7, 6, 6, 1.0);
  const MatchParameters params{2.5f, 0.75f};
  for (int threads : {1, 2}) {
    const Eigen::MatrixXf log_m = FeatureAffinity(fx, fy, params, threads);
    ASSERT_EQ(log_m.rows(), 5);
    ASSERT_EQ(log_m.cols(), 6);
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 6; ++k)
        EXPECT_NEAR(log_m(j, k), -2.5f * ((fx.col(j) - fy.col(k)).squaredNorm() - 0.75f), 1e-5f);
  }
}

TEST(FeatureAffinity, AFixedChannelProductGivesTheSameAffinity) {
  const Eigen::MatrixXf fx = RandomMatrix(7, 5, 11, 1.0), fy = RandomMatrix(7, 6, 12, 1.0);
  const MatchParameters params{2.5f, 0.75f};
  const Eigen::MatrixXf expected = FeatureAffinity(fx, fy, params, 1);
  for (const Eigen::Index fixed : {Eigen::Index{0}, Eigen::Index{4}, Eigen::Index{7}})
    for (int threads : {1, 2}) {
      Eigen::MatrixXf product(5, 6), log_m(5, 6);
      FixedChannelProduct(fx, fy, fixed, product, threads);
      EXPECT_TRUE(product.isApprox(fx.bottomRows(fixed).transpose() * fy.bottomRows(fixed)) ||
                  fixed == 0);
      FeatureAffinity(fx, fy, params, fixed, product, log_m, threads);
      EXPECT_LT((log_m - expected).cwiseAbs().maxCoeff(), 1e-5f) << fixed << " fixed channels";
    }
}

TEST(FeatureAffinity, RefusesAFixedChannelCountOrProductThatDoesNotFit) {
  const Eigen::MatrixXf fx = RandomMatrix(7, 5, 11, 1.0), fy = RandomMatrix(7, 6, 12, 1.0);
  Eigen::MatrixXf product(5, 6), log_m(5, 6);
  EXPECT_THROW(FixedChannelProduct(fx, fy, 8, product, 1), Error);
  EXPECT_THROW(FixedChannelProduct(fx, fy, -1, product, 1), Error);
  Eigen::MatrixXf wrong(6, 5);
  EXPECT_THROW(FixedChannelProduct(fx, fy, 4, wrong, 1), Error);
  EXPECT_THROW(FeatureAffinity(fx, fy, {1.0f, 1.0f}, 4, wrong, log_m, 1), Error);
  EXPECT_THROW(FeatureAffinity(fx, fy, {1.0f, 1.0f}, 4, product, wrong, 1), Error);
}

TEST(EstimateCorrespondences, WeightedMeanOfCadPointsAndRowMass) {
  Points cad(3, 3);
  cad << 0, 1, 0,  //
      0, 0, 2,     //
      0, 0, 0;
  Eigen::MatrixXf m(2, 3);
  m << 0.5f, 0.5f, 0.0f,  //
      0.0f, 0.1f, 0.3f;
  const Correspondences c = EstimateCorrespondences(m, cad);
  EXPECT_NEAR(c.weights(0), 1.0f, 1e-7f);
  EXPECT_NEAR(c.weights(1), 0.4f, 1e-7f);
  EXPECT_TRUE(c.targets.col(0).isApprox(Eigen::Vector3f(0.5f, 0, 0) / (1.0f + 1e-5f)));
  EXPECT_TRUE(c.targets.col(1).isApprox(Eigen::Vector3f(0.1f, 0.6f, 0) / (0.4f + 1e-5f)));
}

}  // namespace
}  // namespace r3pm
