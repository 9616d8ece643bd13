#pragma once
// Batches of registration pairs for training and the fixed validation set.

#include <torch/torch.h>

#include <vector>

#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/shape_pool.h"

namespace r3pm::train {

// Which protocol each training pair follows, by weight. Real scans are partial
// and noisy; the clean protocol alone teaches the network too little.
struct AugmentationMix {
  double p1 = 0.2;          // clean transformed copy
  double p1_partial = 0.4;  // plane crops + clipped noise
  double p2 = 0.4;          // simulated scans (meshes only; falls back to p1-partial)
  double max_rotation_deg = 45.0;
};

struct Batch {
  torch::Tensor source;  // B x N x 3
  torch::Tensor target;  // B x M x 3
  torch::Tensor gt;      // B x 3 x 4 source -> target
};

// Training pair settings for one protocol at N points per side.
PairSettings TrainingPairSettings(PairProtocol protocol, Eigen::Index points,
                                  double max_rotation_deg);

// Batch `index` of a run: pairs drawn from `pool` by a seed derived from (seed, index),
// so a resumed run sees the same data as an uninterrupted one.
Batch MakeBatch(const ShapePool& pool, const AugmentationMix& mix, int batch_size,
                Eigen::Index points, uint64_t seed, int64_t index);

// Stacks pairs (same point counts) into a batch.
Batch Stack(const std::vector<RegistrationPair>& pairs);

}  // namespace r3pm::train
