#include "r3pm/net/r3pm_net.h"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>

#include "net_test_support.h"
#include "r3pm/common/error.h"
#include "r3pm/net/features.h"
#include "r3pm/net/param_net.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::RandomPoints;
using testing::Rotation;
using testing::RotationErrorDegrees;
using testing::SmallArchitecture;
using testing::SmoothCloud;

Eigen::MatrixXd Matrix(const Weights& w, const std::string& name) {
  const Tensor& t = w.tensors.at(name);
  return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
             t.values.data(), t.shape[0], t.shape.size() > 1 ? t.shape[1] : 1)
      .cast<double>();
}

// phi evaluated one point at a time, straight from the tensors.
Eigen::MatrixXd ReferencePhi(const Weights& w, const Points& points) {
  const auto& widths = w.architecture.phi_widths;
  Eigen::MatrixXd out(widths.back(), points.cols());
  for (Eigen::Index j = 0; j < points.cols(); ++j) {
    Eigen::VectorXd h = points.col(j).cast<double>();
    for (size_t i = 0; i + 1 < widths.size(); ++i) {
      const std::string p = "phi." + std::to_string(i);
      h = (Matrix(w, p + ".weight") * h + Matrix(w, p + ".bias")).cwiseMax(0.0);
    }
    out.col(j) = h;
  }
  if (w.architecture.global_feature == GlobalFeatureMode::kAdd) {
    const Eigen::VectorXd pooled = out.rowwise().maxCoeff();
    out.colwise() += pooled;
  }
  return out;
}

void ReferenceGroupNormRelu(const Weights& w, const std::string& prefix, int groups,
                            Eigen::MatrixXd& x) {
  const Eigen::Index per = x.rows() / groups;
  const Eigen::VectorXd gamma = Matrix(w, prefix + ".weight"), beta = Matrix(w, prefix + ".bias");
  for (int g = 0; g < groups; ++g) {
    auto block = x.middleRows(g * per, per);
    const double mean = block.mean();
    const double var = (block.array() - mean).square().mean();
    block = ((block.array() - mean) / std::sqrt(var + 1e-5)).matrix();
    for (Eigen::Index c = 0; c < per; ++c)
      block.row(c) =
          (block.row(c).array() * gamma(g * per + c) + beta(g * per + c)).cwiseMax(0.0).matrix();
  }
}

MatchParameters ReferenceParamNet(const Weights& w, const Points& src, const Points& cad) {
  const Architecture& a = w.architecture;
  Eigen::MatrixXd x(4, src.cols() + cad.cols());
  x << src.cast<double>(), cad.cast<double>(), Eigen::RowVectorXd::Zero(src.cols()),
      Eigen::RowVectorXd::Ones(cad.cols());
  for (size_t i = 0; i + 1 < a.param_widths.size(); ++i) {
    const std::string s = std::to_string(i);
    x = (Matrix(w, "param.conv." + s + ".weight") * x).colwise() +
        Matrix(w, "param.conv." + s + ".bias").col(0);
    ReferenceGroupNormRelu(w, "param.norm." + s, a.param_groups[i], x);
  }
  Eigen::MatrixXd v = x.rowwise().maxCoeff();
  for (size_t i = 0; i + 1 < a.param_head.size(); ++i) {
    const std::string s = std::to_string(i);
    v = Matrix(w, "param.head." + s + ".weight") * v + Matrix(w, "param.head." + s + ".bias");
    if (i + 2 < a.param_head.size())
      ReferenceGroupNormRelu(w, "param.head_norm." + s, a.param_head_groups[i], v);
  }
  return {static_cast<float>(std::log1p(std::exp(v(0)))),
          static_cast<float>(std::log1p(std::exp(v(1))))};
}

TEST(PhiFeatures, MatchesPerPointReferenceForBothGlobalModes) {
  for (GlobalFeatureMode mode : {GlobalFeatureMode::kNone, GlobalFeatureMode::kAdd}) {
    Architecture arch = SmallArchitecture();
    arch.global_feature = mode;
    const Weights w = RandomWeights(arch, 3);
    const Points points = RandomPoints(37, 4);
    const Eigen::MatrixXf f = PhiFeatures(PhiNetFromWeights(w), points, 2);
    ASSERT_EQ(f.rows(), 32);
    ASSERT_EQ(f.cols(), 37);
    EXPECT_LT((f.cast<double>() - ReferencePhi(w, points)).cwiseAbs().maxCoeff(), 1e-5)
        << ToString(mode);
  }
}

TEST(PredictMatchParameters, MatchesDoublePrecisionReference) {
  const Weights w = RandomWeights(SmallArchitecture(), 5);
  const Points src = RandomPoints(23, 6), cad = RandomPoints(31, 7);
  const MatchParameters got = PredictMatchParameters(ParamNetFromWeights(w), src, cad, 1);
  const MatchParameters want = ReferenceParamNet(w, src, cad);
  EXPECT_NEAR(got.beta, want.beta, 1e-5f * std::max(1.0f, want.beta));
  EXPECT_NEAR(got.alpha, want.alpha, 1e-5f * std::max(1.0f, want.alpha));
  EXPECT_GT(got.beta, 0.0f);
  EXPECT_GT(got.alpha, 0.0f);
}

TEST(PredictMatchParameters, PaperSizedNetworkMatchesReference) {
  const Weights w = RandomWeights(PaperArchitecture(), 8);
  const Points src = SmoothCloud(64, 9), cad = SmoothCloud(80, 10);
  const MatchParameters got = PredictMatchParameters(ParamNetFromWeights(w), src, cad, 2);
  const MatchParameters want = ReferenceParamNet(w, src, cad);
  EXPECT_NEAR(got.beta, want.beta, 1e-4f * std::max(1.0f, want.beta));
  EXPECT_NEAR(got.alpha, want.alpha, 1e-4f * std::max(1.0f, want.alpha));
}

class PaperNet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { net_ = new R3pmNet(RandomWeights(PaperArchitecture(), 0)); }
  static void TearDownTestSuite() {
    delete net_;
    net_ = nullptr;
  }
  static const R3pmNet* net_;
};
const R3pmNet* PaperNet::net_ = nullptr;

TEST_F(PaperNet, FeaturesAreDeterministicAndFollowTheHeader) {
  const Points points = SmoothCloud(300, 1);
  const Eigen::MatrixXf a = net_->Features(points, 1), b = net_->Features(points, 1);
  ASSERT_EQ(a.rows(), net_->architecture().feature_dim());
  ASSERT_EQ(a.cols(), 300);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * a.size()), 0);
  const Eigen::MatrixXf two = net_->Features(points, 2);
  EXPECT_LT((a - two).cwiseAbs().maxCoeff(), 1e-5f * std::max(1.0f, a.cwiseAbs().maxCoeff()));
}

TEST_F(PaperNet, RegisterIsDeterministicAcrossRunsAndThreadCounts) {
  const Points cad = SmoothCloud(256, 2);
  const Points source = Rotation(20.0, {1, 1, 0}) * SmoothCloud(200, 3);
  const Eigen::MatrixXf cad_features = net_->Features(cad);
  NetWorkspace ws;
  const CoarseResult a = net_->Register(source, cad, cad_features, 3, ws, 1);
  const CoarseResult b = net_->Register(source, cad, cad_features, 3, ws, 1);
  NetWorkspace other;
  const CoarseResult two = net_->Register(source, cad, cad_features, 3, other, 2);
  ASSERT_EQ(a.iterations.size(), 3u);
  ASSERT_EQ(a.match_weights.size(), 200);
  EXPECT_EQ(std::memcmp(a.transform.data(), b.transform.data(), sizeof(float) * 16), 0);
  EXPECT_EQ(std::memcmp(a.match_weights.data(), b.match_weights.data(), sizeof(float) * 200), 0);
  EXPECT_LT((a.transform - two.transform).cwiseAbs().maxCoeff(), 1e-5f) << a.transform << "\n"
                                                                        << two.transform;
  EXPECT_TRUE(a.iterations.back().transform.isApprox(a.transform));
}

TEST_F(PaperNet, RandomNetworkRegistersASmallRotationToAProperRotation) {
  // An untrained phi acts as a soft nearest-neighbour matcher (ARCHITECTURE §4):
  // on a clean copy it should remove most of a small rotation (about 1 degree
  // is left of 10 on these shapes; 5 point-to-point ICP iterations leave ~0).
  const Points cad = SmoothCloud(512, 4);
  const Eigen::Matrix3f truth = Rotation(10.0, {0.3, -1, 0.6});
  const Points source = truth.transpose() * testing::Shuffled(cad, 5);
  NetWorkspace ws;
  const CoarseResult r = net_->Register(source, cad, net_->Features(cad), 5, ws, 2);
  const Eigen::Matrix3f rot = r.transform.topLeftCorner<3, 3>();
  EXPECT_NEAR(rot.determinant(), 1.0f, 1e-5f);
  EXPECT_TRUE((rot * rot.transpose()).isIdentity(1e-5f));
  for (const CoarseIteration& it : r.iterations) {
    EXPECT_TRUE(it.solved);
    EXPECT_GT(it.beta, 0.0f);
    EXPECT_GT(it.matched_mass, 0.0f);
    EXPECT_LE(it.matched_mass, 1.0f + 1e-5f);
  }
  EXPECT_LT(RotationErrorDegrees(rot, truth), 4.0) << "a random net should act as a soft matcher";
}

TEST_F(PaperNet, IterationsEndOnceTheEstimateStopsMoving) {
  const Points cad = SmoothCloud(512, 4);
  const Eigen::Matrix3f truth = Rotation(10.0, {0.3, -1, 0.6});
  const Points source = truth.transpose() * testing::Shuffled(cad, 5);
  const Eigen::MatrixXf features = net_->Features(cad);
  NetWorkspace ws;
  const CoarseResult all = net_->Register(source, cad, features, 20, ws, 1);
  ASSERT_EQ(all.iterations.size(), 20u) << "converged_step 0 runs every iteration";
  const CoarseResult early = net_->Register(source, cad, features, 20, ws, 1, 1e-3f);
  ASSERT_LT(early.iterations.size(), 20u) << "a clean copy's estimate settles";
  ASSERT_GE(early.iterations.size(), 2u);
  // The last iteration moved no point by more than the step, and the first
  // iterations are the same as without the stop.
  const auto place = [&](const Eigen::Matrix4f& t) -> Points {
    return (t.topLeftCorner<3, 3>() * source).colwise() + t.topRightCorner<3, 1>();
  };
  const size_t k = early.iterations.size();
  EXPECT_LE((place(early.iterations[k - 1].transform) - place(early.iterations[k - 2].transform))
                .colwise()
                .norm()
                .maxCoeff(),
            1e-3f);
  EXPECT_TRUE(early.iterations[k - 1].transform.isApprox(all.iterations[k - 1].transform, 1e-6f));
  // What the skipped iterations would have added is small against the step
  // a GICP start needs.
  EXPECT_LT((place(early.transform) - place(all.transform)).colwise().norm().maxCoeff(), 0.02f);
}

TEST_F(PaperNet, RejectsBadInputNamingIt) {
  const Points cad = SmoothCloud(64, 6);
  const Eigen::MatrixXf f = net_->Features(cad);
  NetWorkspace ws;
  auto code_of = [&](const Points& src, const Eigen::MatrixXf& feats, int iterations) {
    try {
      net_->Register(src, cad, feats, iterations, ws, 1);
    } catch (const Error& e) {
      return e.code();
    }
    return ErrorCode::kInternal;
  };
  EXPECT_EQ(code_of(Points(3, 0), f, 5), ErrorCode::kInvalidArgument);
  Points nan = SmoothCloud(10, 7);
  nan(0, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(code_of(nan, f, 5), ErrorCode::kInvalidArgument);
  EXPECT_EQ(code_of(SmoothCloud(10, 7), f.leftCols(63), 5), ErrorCode::kInvalidArgument);
  EXPECT_EQ(code_of(SmoothCloud(10, 7), f, 0), ErrorCode::kInvalidArgument);
  EXPECT_THROW(net_->Features(Points(3, 0)), Error);
}

TEST(R3pmNet, NothingMatchedKeepsThePreviousEstimateAndSaysSo) {
  // beta = 1e8, alpha ~ 0: every pair is far beyond the threshold, all mass goes to slack.
  Weights w = RandomWeights(SmallArchitecture(), 1);
  std::fill(w.tensors.at("param.head.1.weight").values.begin(),
            w.tensors.at("param.head.1.weight").values.end(), 0.0f);
  w.tensors.at("param.head.1.bias").values = {1e8f, -60.0f};
  const R3pmNet net(std::move(w));
  const Points cad = RandomPoints(40, 2), source = RandomPoints(30, 3);
  NetWorkspace ws;
  const CoarseResult r = net.Register(source, cad, net.Features(cad), 3, ws, 1);
  ASSERT_EQ(r.iterations.size(), 3u);
  for (const CoarseIteration& it : r.iterations) EXPECT_FALSE(it.solved);
  EXPECT_TRUE(r.transform.isIdentity());
  EXPECT_LT(r.match_weights.sum(), 1e-4f);
}

TEST(R3pmNet, RejectsAnArchitectureTheRuntimeCannotRunNamingTheField) {
  Weights w = RandomWeights(SmallArchitecture(), 1);
  w.architecture.param_groups = {3, 4};
  try {
    R3pmNet net(std::move(w));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kUnsupported);
    EXPECT_NE(std::string(e.what()).find("param_groups"), std::string::npos) << e.what();
  }
}

TEST(R3pmNet, LoadsWhatSaveWrote) {
  testing::TempDir dir;
  Weights w = RandomWeights(SmallArchitecture(), 4);
  SaveWeights(dir / "net.r3w", w);
  const auto net = R3pmNet::Load(dir / "net.r3w");
  const Points p = RandomPoints(20, 5);
  const Eigen::MatrixXf a = net->Features(p), b = R3pmNet(w).Features(p);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * a.size()), 0);
  EXPECT_EQ(net->weights().checksum, w.checksum);
}

}  // namespace
}  // namespace r3pm
