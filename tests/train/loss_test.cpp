// The descriptor term and its hit rate: they reward descriptors that single
// out the true counterpart, ignore points that have none, and training on the
// term makes a network's local-context descriptors more distinctive.

#include "loss.h"

#include <gtest/gtest.h>

#include "r3pm/net/weights.h"
#include "tiny_pool.h"
#include "trainer.h"

namespace r3pm::train {
namespace {

// 64 random points in one frame and, for the target, the same points in a
// shuffled order; descriptors random per point and carried with the permutation.
struct Matched {
  torch::Tensor source, target, source_desc, target_desc;
};

Matched MakeMatched() {
  torch::manual_seed(3);
  Matched m;
  m.source = torch::rand({1, 64, 3});
  m.source_desc = torch::randn({1, 64, 16});
  const torch::Tensor perm = torch::randperm(64);
  m.target = m.source.index_select(1, perm);
  m.target_desc = m.source_desc.index_select(1, perm);
  return m;
}

TEST(DescriptorLoss, IsLowForMatchingDescriptorsAndHighForShuffledOnes) {
  const Matched m = MakeMatched();
  const torch::Tensor shuffled = m.target_desc.index_select(1, torch::randperm(64));
  const double matched =
      DescriptorLoss(m.source_desc, m.target_desc, m.source, m.target, 0.01, 0.05).item<double>();
  const double wrong =
      DescriptorLoss(m.source_desc, shuffled, m.source, m.target, 0.01, 0.05).item<double>();
  EXPECT_LT(matched, 0.5);
  EXPECT_GT(wrong, 3.0);  // about log(64) = 4.2 and more for confidently wrong matches
  EXPECT_DOUBLE_EQ(DescriptorHitRate(m.source_desc, m.target_desc, m.source, m.target, 0.01), 1.0);
  EXPECT_LT(DescriptorHitRate(m.source_desc, shuffled, m.source, m.target, 0.01), 0.2);
}

TEST(DescriptorLoss, LeavesOutPointsWithNoCounterpart) {
  const Matched m = MakeMatched();
  const torch::Tensor far = m.source + 10.0;  // nothing within 2 sigma
  const torch::Tensor loss = DescriptorLoss(m.source_desc, m.target_desc, far, m.target, 0.05, 0.1);
  EXPECT_TRUE(std::isfinite(loss.item<double>()));
  EXPECT_EQ(loss.item<double>(), 0.0);
  EXPECT_EQ(DescriptorHitRate(m.source_desc, m.target_desc, far, m.target, 0.1), 0.0);
}

TEST(DescriptorLoss, EntersTheTotalOnlyWhenWeightedAndInTheContextVariant) {
  torch::set_num_threads(1);
  const ShapePool pool = TinyPool();
  const Batch batch = MakeBatch(pool, AugmentationMix{}, 2, 64, 1, 0);
  for (const std::string variant : {"paper", "context"}) {
    const Architecture arch = ArchitectureForVariant(variant);
    R3pmNetTorch model(arch);
    model.LoadWeights(RandomWeights(arch, 1));
    const ForwardOutput out = model.Forward(batch.source, batch.target, 2);
    LossWeights off, on;
    on.descriptor = 0.5;
    const LossTerms a = R3pmLoss(out, batch.source, batch.target, batch.gt, off);
    const LossTerms b = R3pmLoss(out, batch.source, batch.target, batch.gt, on);
    EXPECT_EQ(a.descriptor.item<double>(), 0.0) << variant;
    if (variant == "paper") {
      EXPECT_EQ(b.descriptor.item<double>(), 0.0);
      EXPECT_EQ(b.total.item<double>(), a.total.item<double>());
    } else {
      EXPECT_GT(b.descriptor.item<double>(), 0.0);
      EXPECT_NEAR(b.total.item<double>(),
                  a.total.item<double>() + 0.5 * b.descriptor.item<double>(), 1e-5);
    }
  }
}

TEST(DescriptorLoss, TrainingOnItMakesLocalDescriptorsMoreDistinctive) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  const ShapePool pool = TinyPool();
  const Batch batch = MakeBatch(pool, AugmentationMix{1, 0, 0, 45}, 2, 128, 1, 0);  // clean copies
  const Architecture arch = ArchitectureForVariant("context");
  R3pmNetTorch model(arch);
  model.LoadWeights(RandomWeights(arch, 1));
  const torch::Tensor aligned = ApplyTransform(batch.gt, batch.source);
  auto loss = [&] {
    return DescriptorLoss(model.LocalFeatures(batch.source), model.LocalFeatures(batch.target),
                          aligned, batch.target, 0.05, 0.1);
  };
  const std::vector<Batch> val = {batch};
  const double hits_before = ValidationDescriptorHits(model, val);
  const double first = loss().item<double>();
  torch::optim::Adam optimizer(model.parameters(), torch::optim::AdamOptions(3e-3));
  for (int step = 0; step < 30; ++step) {
    const torch::Tensor l = loss();
    optimizer.zero_grad();
    l.backward();
    optimizer.step();
  }
  const double last = loss().item<double>();
  const double hits_after = ValidationDescriptorHits(model, val);
  EXPECT_LT(last, first - 0.1) << "first " << first << " last " << last;
  EXPECT_GT(hits_after, hits_before) << "before " << hits_before << " after " << hits_after;
}

}  // namespace
}  // namespace r3pm::train
