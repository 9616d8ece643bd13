#pragma once
// The training run: Adam on the R3PM-Net loss within a time budget, periodic
// validation on a fixed set, checkpoints that a later run resumes from.

#include <filesystem>
#include <string>
#include <vector>

#include "loss.h"
#include "training_data.h"

namespace r3pm::train {

struct TrainerSettings {
  std::filesystem::path out_dir = "train-out";
  double minutes = 10;     // wall-time budget of this run (resumed runs add to it)
  int64_t max_steps = -1;  // stop after this many steps in total (-1: no limit)
  int batch_size = 8;
  Eigen::Index points = 512;  // N = M per side
  int train_iterations = 2;   // registration iterations in training (paper: 2)
  int val_iterations = 5;     // inference iterations for validation
  double learning_rate = 1e-3;
  double lr_half_life = 0;  // steps over which the rate halves (0: constant)
  double lr_min = 1e-5;     // floor of the decayed rate
  uint64_t seed = 1;
  int threads = 2;
  double checkpoint_minutes = 5;
  int validate_every = 200;  // steps
  int log_every = 20;        // steps
  bool resume = false;
  std::filesystem::path init;  // start from these weights (fine-tuning)
  std::string model_version = "r3pm";
  AugmentationMix mix;
  LossWeights loss;
  std::string data_description;  // recorded in the weights metadata
};

struct TrainingSummary {
  int64_t steps = 0;
  double wall_seconds = 0;
  double first_loss = 0, last_loss = 0;  // mean over the first / last logging window
  double best_val_rre = 0;
  int64_t best_step = 0;
  std::filesystem::path best_weights;
};

// The learning rate at `step`: halves every lr_half_life steps down to lr_min
// (constant when lr_half_life is 0). A function of the step alone, so a resumed
// run follows the same schedule as an uninterrupted one.
double LearningRateAt(const TrainerSettings& settings, int64_t step);

// Validation RRE (degrees) per pair, network alone, torch forward.
std::vector<double> ValidationRre(const R3pmNetTorch& model, const std::vector<Batch>& val,
                                  int iterations);

// Mean DescriptorHitRate of the local-context descriptors over `val` (context
// variant): the share of points whose cosine-nearest descriptor on the other
// cloud is within `radius` of the true position, as the global starts use them.
double ValidationDescriptorHits(const R3pmNetTorch& model, const std::vector<Batch>& val,
                                double radius = 0.1);

// The weights a run starts from: out_dir's checkpoint when resuming, else
// `init`, else seeded random weights of `architecture`. Reads the file once.
Weights StartWeights(const Architecture& architecture, const TrainerSettings& settings);

// Trains the network of `initial` (StartWeights; its architecture is the run's).
TrainingSummary Train(const Weights& initial, const ShapePool& train_pool,
                      const std::vector<Batch>& validation, const TrainerSettings& settings);
// The same from StartWeights(architecture, settings).
TrainingSummary Train(const Architecture& architecture, const ShapePool& train_pool,
                      const std::vector<Batch>& validation, const TrainerSettings& settings);

}  // namespace r3pm::train
