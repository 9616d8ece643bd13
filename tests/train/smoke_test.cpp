// A tiny training run end to end: the loss goes down, the run checkpoints,
// exports a weights file the runtime loads, and resumes.

#include <gtest/gtest.h>

#include <cmath>

#include "r3pm/net/r3pm_net.h"
#include "support/temp_dir.h"
#include "tiny_pool.h"
#include "trainer.h"

namespace r3pm::train {
namespace {

class TrainingLoss : public ::testing::TestWithParam<std::string> {};

TEST_P(TrainingLoss, DecreasesOnAFixedBatch) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  const ShapePool pool = TinyPool();
  const Batch batch = MakeBatch(pool, AugmentationMix{}, 4, 64, 1, 0);
  const Architecture arch = ArchitectureForVariant(GetParam());
  R3pmNetTorch model(arch);
  model.LoadWeights(RandomWeights(arch, 1));
  torch::optim::Adam optimizer(model.parameters(), torch::optim::AdamOptions(1e-3));
  std::vector<double> losses;
  for (int step = 0; step < 20; ++step) {
    const LossTerms loss = R3pmLoss(model.Forward(batch.source, batch.target, 2), batch.source,
                                    batch.target, batch.gt, {});
    optimizer.zero_grad();
    loss.total.backward();
    optimizer.step();
    losses.push_back(loss.total.item<double>());
  }
  const double first = (losses[0] + losses[1] + losses[2]) / 3,
               last = (losses[17] + losses[18] + losses[19]) / 3;
  EXPECT_LT(last, 0.8 * first) << "first " << first << " last " << last;
}

INSTANTIATE_TEST_SUITE_P(Variants, TrainingLoss, ::testing::Values("paper", "context"));

TEST(LearningRateAt, HalvesEveryHalfLifeDownToTheFloor) {
  TrainerSettings s;
  s.learning_rate = 1e-3;
  EXPECT_EQ(LearningRateAt(s, 5000), 1e-3);  // no half-life: constant
  s.lr_half_life = 2000;
  s.lr_min = 1e-4;
  EXPECT_DOUBLE_EQ(LearningRateAt(s, 0), 1e-3);
  EXPECT_DOUBLE_EQ(LearningRateAt(s, 2000), 5e-4);
  EXPECT_DOUBLE_EQ(LearningRateAt(s, 4000), 2.5e-4);
  EXPECT_NEAR(LearningRateAt(s, 1000), 1e-3 / std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(LearningRateAt(s, 100000), 1e-4);
}

TEST(TrainingSmokeTest, RunExportsReloadsAndResumes) {
  testing::TempDir dir;
  const ShapePool pool = TinyPool();
  std::vector<Batch> validation = {MakeBatch(pool, AugmentationMix{}, 2, 64, 9, 0)};
  TrainerSettings s;
  s.out_dir = dir.path();
  s.minutes = 10;
  s.max_steps = 10;
  s.batch_size = 2;
  s.points = 64;
  s.threads = 1;
  s.validate_every = 5;
  s.log_every = 5;
  s.model_version = "smoke";
  const TrainingSummary first = Train(PaperArchitecture(), pool, validation, s);
  EXPECT_EQ(first.steps, 10);
  ASSERT_TRUE(std::filesystem::exists(dir / "checkpoint.r3w"));
  ASSERT_TRUE(std::filesystem::exists(dir / "best.r3w"));
  const auto net = R3pmNet::Load(dir / "checkpoint.r3w");
  EXPECT_EQ(net->weights().model_version, "smoke");
  EXPECT_NE(net->weights().metadata_json.find("\"step\":10"), std::string::npos);

  s.resume = true;
  s.max_steps = 15;
  const TrainingSummary resumed = Train(PaperArchitecture(), pool, validation, s);
  EXPECT_EQ(resumed.steps, 15);
}

}  // namespace
}  // namespace r3pm::train
