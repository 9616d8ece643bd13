// r3pm-train: trains R3PM-Net on generated parts (and optional mesh / point
// directories), exports the runtime weights file, and evaluates weights files.

#include <CLI/CLI.hpp>
#include <iostream>
#include <sstream>

#include "evaluation.h"
#include "r3pm/common/error.h"
#include "r3pm/net/weights.h"
#include "trainer.h"

namespace {

std::set<std::string> SplitList(const std::string& text) {
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.insert(item);
  return out;
}

// ModelNet40 classes kept out of training so that evaluation sees unseen categories.
constexpr const char* kDefaultHoldoutClasses =
    "airplane,bathtub,car,chair,guitar,lamp,person,toilet";

// Generator seeds: training [0, N), validation and evaluation ranges far apart.
constexpr uint64_t kValidationSeedBase = 1'000'000;
constexpr uint64_t kEvaluationSeedBase = 2'000'000;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"r3pm-train: train R3PM-Net and export the runtime weights file", "r3pm-train"};
  r3pm::train::TrainerSettings s;
  std::vector<std::string> mesh_dirs, point_dirs;
  std::string cad_dir, holdout = kDefaultHoldoutClasses, export_path, global_feature = "none",
                       variant = "paper";
  std::string eval_model, protocol = "p1";
  int generated = 2000, val_shapes = 32, eval_pairs = 100, eval_iterations = 5,
      part_resolution = 40;
  double eval_rotation = 45;
  bool cad_only = false;
  app.add_option("--out", s.out_dir, "Run directory: checkpoints, best.r3w, state.json")
      ->capture_default_str();
  app.add_option("--minutes", s.minutes, "Wall-time budget of this run")->capture_default_str();
  app.add_option("--steps", s.max_steps, "Stop after this many steps in total (-1: budget only)")
      ->capture_default_str();
  app.add_flag("--resume", s.resume, "Continue the run in --out from its last checkpoint");
  app.add_option("--init", s.init, "Start from these weights (fine-tuning)");
  app.add_option("--cad-dir", cad_dir, "Your own CAD meshes to train / fine-tune on");
  app.add_flag("--cad-only", cad_only, "Train only on --cad-dir (no generated parts)");
  app.add_option("--mesh-dir", mesh_dirs, "Extra mesh directories (STL/OBJ/OFF/PLY)");
  app.add_option("--point-dir", point_dirs,
                 "Extra point-file directories (x,y,z[,nx,ny,nz], class per sub-directory)");
  app.add_option("--holdout-classes", holdout, "Point-file classes kept out of training")
      ->capture_default_str();
  app.add_option("--generated", generated, "Procedural parts in the training pool")
      ->capture_default_str();
  app.add_option("--part-resolution", part_resolution, "Marching grid of generated parts")
      ->capture_default_str();
  app.add_option("--val-shapes", val_shapes, "Held-out generated parts in the validation set")
      ->capture_default_str();
  app.add_option("--batch", s.batch_size, "Pairs per step")->capture_default_str();
  app.add_option("--points", s.points, "Points per cloud in training")->capture_default_str();
  app.add_option("--lr", s.learning_rate, "Adam learning rate")->capture_default_str();
  app.add_option("--lr-half-life", s.lr_half_life,
                 "Steps over which the learning rate halves (0: constant)")
      ->capture_default_str();
  app.add_option("--lr-min", s.lr_min, "Floor of the decayed learning rate")->capture_default_str();
  app.add_option("--train-iterations", s.train_iterations,
                 "Registration iterations per training pair")
      ->capture_default_str();
  app.add_option("--seed", s.seed, "Seed of data order and initialisation")->capture_default_str();
  app.add_option("--threads", s.threads, "CPU threads")->capture_default_str();
  app.add_option("--checkpoint-minutes", s.checkpoint_minutes, "Minutes between checkpoints")
      ->capture_default_str();
  app.add_option("--validate-every", s.validate_every, "Steps between validations")
      ->capture_default_str();
  app.add_option("--log-every", s.log_every, "Steps between progress lines")->capture_default_str();
  app.add_option("--mix-p1", s.mix.p1, "Weight of clean pairs")->capture_default_str();
  app.add_option("--mix-partial", s.mix.p1_partial, "Weight of cropped + noisy pairs")
      ->capture_default_str();
  app.add_option("--mix-scan", s.mix.p2, "Weight of simulated-scan pairs")->capture_default_str();
  app.add_option("--max-rotation", s.mix.max_rotation_deg, "Largest Euler angle of training poses")
      ->capture_default_str();
  app.add_option("--descriptor-loss", s.loss.descriptor,
                 "Weight of the local-context descriptor term (context variant; 0: off)")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  app.add_option("--descriptor-sigma", s.loss.descriptor_sigma,
                 "Spread of the descriptor term's soft positives")
      ->check(CLI::Range(1e-3, 1.0))
      ->capture_default_str();
  app.add_option("--descriptor-temperature", s.loss.descriptor_temperature,
                 "Temperature of the descriptor softmax")
      ->check(CLI::Range(1e-3, 10.0))
      ->capture_default_str();
  app.add_option("--global-feature", global_feature,
                 "How phi's pooled vector enters descriptors: none | add")
      ->capture_default_str();
  app.add_option("--variant", variant,
                 "Network variant: paper | context (paper + local geometric context)")
      ->capture_default_str();
  app.add_option("--model-version", s.model_version, "Version string written into the weights")
      ->capture_default_str();
  app.add_option("--export", export_path, "Copy the best weights here at the end");
  app.add_option("--eval", eval_model, "Evaluate this weights file instead of training");
  app.add_option("--protocol", protocol, "Evaluation protocol: p1 | p1-partial | p2")
      ->capture_default_str();
  app.add_option("--eval-pairs", eval_pairs, "Evaluation pairs")->capture_default_str();
  app.add_option("--eval-rotation", eval_rotation, "Largest Euler angle of evaluation poses")
      ->capture_default_str();
  app.add_option("--eval-iterations", eval_iterations, "Inference iterations K")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    r3pm::ShapePoolSettings pool_settings;
    pool_settings.threads = s.threads;
    pool_settings.part_resolution = part_resolution;
    const auto holdout_set = SplitList(holdout);

    if (!eval_model.empty()) {
      r3pm::ShapePool pool(pool_settings);
      if (!point_dirs.empty() || !mesh_dirs.empty()) {
        for (const auto& d : point_dirs) pool.AddDirectory(d, {}, holdout_set);
        for (const auto& d : mesh_dirs) pool.AddDirectory(d);
      } else {
        pool.AddGeneratedParts(kEvaluationSeedBase, std::min(eval_pairs, 200));
      }
      const r3pm::PairSettings ps =
          r3pm::ProtocolSettings(r3pm::PairProtocolFromString(protocol), eval_rotation);
      const auto report = r3pm::train::Evaluate(eval_model, pool, ps, eval_pairs, 7,
                                                eval_iterations, s.points, s.threads);
      auto print = [](const char* name, const r3pm::train::EvaluationSummary& e) {
        std::cout << name << ": pairs " << e.pairs << "  RRE mean " << e.rre_mean << " median "
                  << e.rre_median << " deg  RTE mean " << e.rte_mean << "  success "
                  << 100 * e.success_rate << " %  time median " << e.ms_median << " ms\n";
      };
      std::cout << "protocol " << protocol << " on " << pool.size() << " held-out shapes\n";
      print("r3pm", report.network);
      print("r3pm+gicp", report.network_gicp);
      return 0;
    }

    r3pm::ShapePool train_pool(pool_settings);
    std::ostringstream data;
    if (!cad_only) {
      train_pool.AddGeneratedParts(0, generated);
      data << generated << " generated parts (seeds 0.." << generated - 1 << ")";
    }
    if (!cad_dir.empty()) {
      const int n = train_pool.AddDirectory(cad_dir);
      data << "; " << n << " CAD files from " << cad_dir;
    }
    for (const auto& d : mesh_dirs)
      data << "; " << train_pool.AddDirectory(d) << " meshes from " << d;
    for (const auto& d : point_dirs)
      data << "; " << train_pool.AddDirectory(d, holdout_set) << " point files from " << d
           << " (held out: " << holdout << ")";
    if (train_pool.empty())
      throw r3pm::Error(r3pm::ErrorCode::kInvalidArgument, "no training shapes");
    s.data_description = data.str();
    std::cout << "training pool: " << s.data_description << "\n";

    r3pm::ShapePool val_pool(pool_settings);
    val_pool.AddGeneratedParts(kValidationSeedBase, val_shapes);
    std::vector<r3pm::train::Batch> validation;
    r3pm::train::AugmentationMix val_mix = s.mix;
    val_mix.p1 = 0;  // validate where the work is: partial and scanned
    for (int b = 0; b < std::max(1, val_shapes / 8); ++b)
      validation.push_back(r3pm::train::MakeBatch(val_pool, val_mix, 8, s.points, 424242, b));

    r3pm::Architecture arch = r3pm::ArchitectureForVariant(variant);
    arch.global_feature = r3pm::GlobalFeatureModeFromString(global_feature);
    // Resuming and fine-tuning continue the network they start from.
    const r3pm::Weights start = r3pm::train::StartWeights(arch, s);
    if (s.resume || !s.init.empty()) {
      const std::filesystem::path file = s.resume ? s.out_dir / "checkpoint.r3w" : s.init;
      const bool chosen = app.get_option("--variant")->count() > 0 ||
                          app.get_option("--global-feature")->count() > 0;
      if (chosen && !arch.Difference(start.architecture).empty())
        throw r3pm::Error(r3pm::ErrorCode::kInvalidArgument,
                          file.string() +
                              " is a different network than --variant/--global-feature ask for (" +
                              arch.Difference(start.architecture) + ")");
    }
    const auto summary = r3pm::train::Train(start, train_pool, validation, s);
    std::cout << "done: " << summary.steps << " steps in " << summary.wall_seconds / 60
              << " min; loss " << summary.first_loss << " -> " << summary.last_loss
              << "; best validation RRE " << summary.best_val_rre << " deg at step "
              << summary.best_step << "\n";
    if (!export_path.empty()) {
      std::filesystem::copy_file(summary.best_weights, export_path,
                                 std::filesystem::copy_options::overwrite_existing);
      std::cout << "exported " << summary.best_weights.string() << " -> " << export_path << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "r3pm-train: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
