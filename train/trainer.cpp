#include "trainer.h"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "r3pm/common/error.h"
#include "r3pm/net/weights.h"

namespace r3pm::train {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

struct RunState {
  int64_t step = 0;
  double elapsed_s = 0;
  double best_val_rre = 1e9;
  int64_t best_step = -1;
};

void SaveState(const std::filesystem::path& path, const RunState& s) {
  nlohmann::json j = {{"step", s.step},
                      {"elapsed_s", s.elapsed_s},
                      {"best_val_rre", s.best_val_rre},
                      {"best_step", s.best_step}};
  const auto tmp = path.string() + ".tmp";
  std::ofstream(tmp) << j.dump(2) << "\n";
  std::filesystem::rename(tmp, path);
}

RunState LoadState(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kNotFound, "cannot resume: " + path.string() + " is missing");
  const auto j = nlohmann::json::parse(in);
  RunState s;
  s.step = j.at("step");
  s.elapsed_s = j.at("elapsed_s");
  s.best_val_rre = j.at("best_val_rre");
  s.best_step = j.at("best_step");
  return s;
}

void Export(const R3pmNetTorch& model, const TrainerSettings& settings, const RunState& state,
            const std::filesystem::path& path) {
  Weights w = model.ToWeights();
  w.model_version = settings.model_version;
  nlohmann::json meta = {{"trainer", "r3pm-train"},
                         {"step", state.step},
                         {"pairs_seen", state.step * settings.batch_size},
                         {"wall_seconds", state.elapsed_s},
                         {"points", settings.points},
                         {"batch_size", settings.batch_size},
                         {"train_iterations", settings.train_iterations},
                         {"learning_rate", settings.learning_rate},
                         {"lr_half_life", settings.lr_half_life},
                         {"seed", settings.seed},
                         {"mix",
                          {{"p1", settings.mix.p1},
                           {"p1_partial", settings.mix.p1_partial},
                           {"p2", settings.mix.p2},
                           {"max_rotation_deg", settings.mix.max_rotation_deg}}},
                         {"loss",
                          {{"feature_alignment", settings.loss.feature_alignment},
                           {"inlier", settings.loss.inlier},
                           {"descriptor", settings.loss.descriptor},
                           {"descriptor_sigma", settings.loss.descriptor_sigma},
                           {"descriptor_temperature", settings.loss.descriptor_temperature}}},
                         {"data", settings.data_description},
                         {"best_val_rre", state.best_val_rre}};
  w.metadata_json = meta.dump();
  const auto tmp = path.string() + ".tmp";
  SaveWeights(tmp, w);
  std::filesystem::rename(tmp, path);
}

}  // namespace

double LearningRateAt(const TrainerSettings& settings, int64_t step) {
  if (settings.lr_half_life <= 0) return settings.learning_rate;
  return std::max(
      settings.lr_min,
      settings.learning_rate * std::pow(0.5, static_cast<double>(step) / settings.lr_half_life));
}

std::vector<double> ValidationRre(const R3pmNetTorch& model, const std::vector<Batch>& val,
                                  int iterations) {
  torch::NoGradGuard no_grad;
  std::vector<double> rre;
  for (const Batch& b : val) {
    const ForwardOutput out = model.Forward(b.source, b.target, iterations);
    const torch::Tensor r = out.iterations.back().transform.slice(2, 0, 3);
    const torch::Tensor r_gt = b.gt.slice(2, 0, 3);
    const torch::Tensor trace = torch::matmul(r_gt, r.transpose(1, 2)).diagonal(0, 1, 2).sum(1);
    const torch::Tensor angle = torch::acos(torch::clamp((trace - 1) / 2, -1, 1)) * (180.0 / M_PI);
    for (int64_t i = 0; i < angle.size(0); ++i) rre.push_back(angle[i].item<double>());
  }
  return rre;
}

double ValidationDescriptorHits(const R3pmNetTorch& model, const std::vector<Batch>& val,
                                double radius) {
  torch::NoGradGuard no_grad;
  double sum = 0;
  for (const Batch& b : val)
    sum += DescriptorHitRate(model.LocalFeatures(b.source), model.LocalFeatures(b.target),
                             ApplyTransform(b.gt, b.source), b.target, radius);
  return val.empty() ? 0 : sum / static_cast<double>(val.size());
}

Weights StartWeights(const Architecture& architecture, const TrainerSettings& settings) {
  if (settings.resume) return LoadWeights(settings.out_dir / "checkpoint.r3w");
  if (!settings.init.empty()) return LoadWeights(settings.init);
  return RandomWeights(architecture, settings.seed);
}

TrainingSummary Train(const Architecture& architecture, const ShapePool& train_pool,
                      const std::vector<Batch>& validation, const TrainerSettings& settings) {
  return Train(StartWeights(architecture, settings), train_pool, validation, settings);
}

TrainingSummary Train(const Weights& initial, const ShapePool& train_pool,
                      const std::vector<Batch>& validation, const TrainerSettings& settings) {
  // The N x M affinities are freed and re-allocated every step; keep them off
  // fresh mmaps, which cost up to 15x in page faults (TOOLCHAIN.md).
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // Sharp matches put many exp(log m) values in the float denormal range, where
  // every multiply is ~100x slower: flush them to zero (this thread's FPU state).
  // The FPU mode is per thread: set it on the caller and on torch's intra-op workers.
  torch::set_num_threads(settings.threads);
  at::globalContext().setFlushDenormal(true);
  at::parallel_for(0, 256, 1, [](int64_t, int64_t) { at::globalContext().setFlushDenormal(true); });
  torch::manual_seed(settings.seed);
  std::filesystem::create_directories(settings.out_dir);
  const auto checkpoint = settings.out_dir / "checkpoint.r3w";
  const auto optimizer_file = settings.out_dir / "optimizer.pt";
  const auto state_file = settings.out_dir / "state.json";
  const auto best_file = settings.out_dir / "best.r3w";

  const Architecture& architecture = initial.architecture;
  R3pmNetTorch model(architecture);
  model.LoadWeights(initial);
  RunState state;
  if (settings.resume) {
    state = LoadState(state_file);
    std::cout << "resumed at step " << state.step << " (" << state.elapsed_s / 60
              << " min trained)\n";
  } else if (!settings.init.empty()) {
    std::cout << "initialised from " << settings.init << "\n";
  }
  torch::optim::Adam optimizer(model.parameters(),
                               torch::optim::AdamOptions(settings.learning_rate));
  if (settings.resume && std::filesystem::exists(optimizer_file))
    torch::load(optimizer, optimizer_file.string());

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const double start_elapsed = state.elapsed_s;
  auto elapsed = [&] {
    return start_elapsed + std::chrono::duration<double>(Clock::now() - start).count();
  };
  const double budget_s = start_elapsed + settings.minutes * 60.0;
  auto last_checkpoint = Clock::now();
  TrainingSummary summary;
  double window_loss = 0;
  int window = 0;
  auto window_start = Clock::now();
  bool first_window = true;

  auto save_checkpoint = [&] {
    state.elapsed_s = elapsed();
    Export(model, settings, state, checkpoint);
    torch::save(optimizer, optimizer_file.string());
    SaveState(state_file, state);
    last_checkpoint = Clock::now();
  };

  // Set every step, after the optimizer file (which stores a rate) was loaded.
  auto set_learning_rate = [&] {
    const double lr = LearningRateAt(settings, state.step);
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    return lr;
  };

  while (elapsed() < budget_s && (settings.max_steps < 0 || state.step < settings.max_steps)) {
    const double lr = set_learning_rate();
    const Batch batch = MakeBatch(train_pool, settings.mix, settings.batch_size, settings.points,
                                  settings.seed, state.step);
    LossTerms loss;
    try {
      const ForwardOutput out =
          model.Forward(batch.source, batch.target, settings.train_iterations);
      loss = R3pmLoss(out, batch.source, batch.target, batch.gt, settings.loss);
      optimizer.zero_grad();
      loss.total.backward();
      optimizer.step();
    } catch (const c10::Error& e) {
      // Non-finite weights surface as a failed SVD deep in torch; say what happened.
      const std::string what = e.what_without_backtrace();
      throw Error(ErrorCode::kInternal, "training diverged at step " +
                                            std::to_string(state.step + 1) + ": " +
                                            what.substr(0, what.find('\n')));
    }
    ++state.step;
    const double value = loss.total.item<double>();
    if (!std::isfinite(value))
      throw Error(ErrorCode::kInternal, "training diverged: loss is " + std::to_string(value) +
                                            " at step " + std::to_string(state.step));
    window_loss += value;
    ++window;
    if (state.step % settings.log_every == 0) {
      const double dt = std::chrono::duration<double>(Clock::now() - window_start).count();
      const double mean = window_loss / window;
      if (first_window) summary.first_loss = mean, first_window = false;
      summary.last_loss = mean;
      std::cout << "step " << state.step << "  loss " << std::setprecision(4) << mean << " (reg "
                << loss.registration.item<double>() << ", feat "
                << loss.feature_alignment.item<double>() << ", inlier "
                << loss.inlier.item<double>() << ", desc " << loss.descriptor.item<double>()
                << ")  " << std::setprecision(3) << window * settings.batch_size / dt
                << " pairs/s  lr " << lr << "  " << elapsed() / 60 << " min" << std::endl;
      window_loss = 0;
      window = 0;
      window_start = Clock::now();
    }
    const bool last =
        elapsed() >= budget_s || (settings.max_steps >= 0 && state.step >= settings.max_steps);
    if (!validation.empty() && (state.step % settings.validate_every == 0 || last)) {
      const auto rre = ValidationRre(model, validation, settings.val_iterations);
      const double mean = Mean(rre);
      std::cout << "validate step " << state.step << "  RRE mean " << mean << " median "
                << Median(rre) << " deg over " << rre.size() << " pairs";
      if (architecture.has_local_context())
        std::cout << "  descriptor hits " << 100 * ValidationDescriptorHits(model, validation)
                  << " %";
      std::cout << std::endl;
      if (mean < state.best_val_rre) {
        state.best_val_rre = mean;
        state.best_step = state.step;
        state.elapsed_s = elapsed();
        Export(model, settings, state, best_file);
      }
    }
    if (std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >
        settings.checkpoint_minutes * 60)
      save_checkpoint();
  }
  save_checkpoint();
  summary.steps = state.step;
  summary.wall_seconds = state.elapsed_s;
  summary.best_val_rre = state.best_val_rre;
  summary.best_step = state.best_step;
  summary.best_weights = std::filesystem::exists(best_file) ? best_file : checkpoint;
  return summary;
}

}  // namespace r3pm::train
