// The libtorch trainer and the Eigen runtime compute the same network.

#include <gtest/gtest.h>

#include <cstring>

#include "r3pm/geometry/sampling.h"
#include "r3pm/net/local_context.h"
#include "r3pm/net/r3pm_net.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/pair_generator.h"
#include "torch_model.h"
#include "training_data.h"

namespace r3pm::train {
namespace {

torch::Tensor ToTorch(const Points& p) {
  torch::Tensor t = torch::empty({1, p.cols(), 3});
  std::memcpy(t.data_ptr<float>(), p.data(), sizeof(float) * 3 * static_cast<size_t>(p.cols()));
  return t;
}

Eigen::Matrix4f ToEigen(const torch::Tensor& transform) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  auto a = transform.accessor<float, 3>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = a[0][r][c];
  return m;
}

// The paper's variant with each global-feature mode, and the context variant.
Architecture ArchitectureNamed(const std::string& name) {
  if (name == "context") return ContextArchitecture();
  Architecture a = PaperArchitecture();
  a.global_feature = name == "paper_add" ? GlobalFeatureMode::kAdd : GlobalFeatureMode::kNone;
  return a;
}

class ParityTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    arch_ = ArchitectureNamed(GetParam());
    weights_ = RandomWeights(arch_, 11);
    torch_model_ = std::make_unique<R3pmNetTorch>(arch_);
    torch_model_->LoadWeights(weights_);
    eigen_model_ = std::make_unique<R3pmNet>(weights_);
    const TriangleMesh mesh = GenerateCranfieldPart(CranfieldPart::kAngleBracket, 32);
    PairShape shape{&mesh, nullptr};
    PairSettings s;
    s.protocol = PairProtocol::kP1Partial;
    s.source_points = 96;
    s.target_points = 128;
    s.max_rotation_deg = 20;
    // Normalize the bracket to the unit sphere, as the pipeline would.
    TriangleMesh unit = mesh;
    const Eigen::Vector3f c = unit.vertices.rowwise().mean();
    unit.vertices =
        (unit.vertices.colwise() - c) / (unit.vertices.colwise() - c).colwise().norm().maxCoeff();
    shape.mesh = &unit;
    pair_ = MakePair(shape, s, 3);
  }
  Architecture arch_;
  Weights weights_;
  std::unique_ptr<R3pmNetTorch> torch_model_;
  std::unique_ptr<R3pmNet> eigen_model_;
  RegistrationPair pair_;
};

TEST_P(ParityTest, FeaturesAgree) {
  torch::NoGradGuard no_grad;
  const torch::Tensor t = torch_model_->Features(ToTorch(pair_.source))[0];  // N x D
  const Eigen::MatrixXf e = eigen_model_->Features(pair_.source);            // D x N
  ASSERT_EQ(e.cols(), t.size(0));
  ASSERT_EQ(e.rows(), t.size(1));
  const Eigen::Map<const Eigen::MatrixXf> tt(t.contiguous().data_ptr<float>(), e.rows(), e.cols());
  EXPECT_LT((tt - e).norm() / e.norm(), 1e-4);
}

TEST_P(ParityTest, TransformsAgreeForOneAndSeveralIterations) {
  torch::NoGradGuard no_grad;
  const Eigen::MatrixXf target_features = eigen_model_->Features(pair_.target);
  for (int k : {1, 3}) {
    const ForwardOutput out =
        torch_model_->Forward(ToTorch(pair_.source), ToTorch(pair_.target), k);
    NetWorkspace workspace;
    const CoarseResult e =
        eigen_model_->Register(pair_.source, pair_.target, target_features, k, workspace);
    const Eigen::Matrix4f t = ToEigen(out.iterations.back().transform);
    EXPECT_LT((t - e.transform).cwiseAbs().maxCoeff(), 1e-4) << "K = " << k << "\ntorch\n"
                                                             << t << "\neigen\n"
                                                             << e.transform;
    EXPECT_NEAR(out.iterations.back().beta.item<float>(), e.iterations.back().beta,
                1e-4 * (1 + e.iterations.back().beta));
    EXPECT_NEAR(out.iterations.back().alpha.item<float>(), e.iterations.back().alpha,
                1e-4 * (1 + e.iterations.back().alpha));
  }
}

TEST(LocalPairInputs, AreTheRuntimesPairFeaturesPerCloud) {
  const Points a =
      GenerateCranfieldPart(CranfieldPart::kAngleBracket, 24).vertices.leftCols(80) / 100.0f;
  const Points b = a * 0.5f;
  torch::Tensor batch = torch::cat({ToTorch(a), ToTorch(b)}, 0);
  const torch::Tensor t = LocalPairInputs(batch, 6, 0.3);
  ASSERT_EQ(t.sizes(), (std::vector<int64_t>{2, 80, 6, kLocalPairInputs}));
  const Eigen::MatrixXf eb = LocalPairFeatures(b, 6, 0.3f);
  const Eigen::Map<const Eigen::MatrixXf> tb(t[1].contiguous().data_ptr<float>(), eb.rows(),
                                             eb.cols());
  EXPECT_EQ((tb - eb).cwiseAbs().maxCoeff(), 0.0f);
}

INSTANTIATE_TEST_SUITE_P(Variants, ParityTest, ::testing::Values("paper", "paper_add", "context"));

}  // namespace
}  // namespace r3pm::train
