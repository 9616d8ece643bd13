#pragma once
// What one `r3pm register` run sets up once and reuses for every scan it
// registers: the options, the network and the CAD model.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "hypothesis_flags.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm::cli {

struct RegisterArgs {
  std::string cad, cad_dir, scan, scan_dir, model, out, initial_guess;
  std::string coarse = "r3pm", refine = "gicp";
  std::string scan_unit, cad_unit;
  int iterations = 5, threads = 1;
  long points = 512, fine_points = 1024;
  double tolerance = 0;
  std::string sensor;  // "x,y,z" in scan units
  HypothesisFlags hypotheses;
  uint64_t seed = 0;
  bool json = false;
};

struct RegisterSession {
  RegistrationOptions options;
  std::shared_ptr<const R3pmNet> net;  // null with --coarse none
  std::string model_version = "none";
  std::filesystem::path cad_file;
  std::shared_ptr<const CadModel> cad;
  double load_ms = 0;  // options, model and CAD, before the first scan
};

// The flags of every command that registers (register, inspect, identify):
// model, methods, sizes, tolerance, hypotheses, sensor, seed, threads, units,
// initial guess, --json. Returns --model, whose count tells whether it was given.
CLI::Option* AddRegistrationFlags(CLI::App& command, RegisterArgs& args);

// The options the flags ask for, checked (no CAD model is needed for them).
RegistrationOptions OptionsFromArgs(const RegisterArgs& args);

// Text of a 4x4 matrix as JSON rows.
nlohmann::json MatrixJson(const Eigen::Matrix4d& m);

// The network the options need (null with --coarse none), from --model or the
// bundled default; *model_version names it ("none" without one).
std::shared_ptr<const R3pmNet> LoadNetwork(const RegisterArgs& args,
                                           const RegistrationOptions& options, bool model_given,
                                           std::string* model_version);

// Checks the options, loads the model (unless --coarse none) and builds the CAD
// model from --cad: a mesh or cloud file, or the id of a file in --cad-dir.
RegisterSession OpenSession(const RegisterArgs& args, bool model_given);

// The documented, stable JSON of one registered scan (README, "Result JSON").
nlohmann::json ResultJson(const RegisterArgs& args, const RegisterSession& session,
                          const std::filesystem::path& scan, const RegistrationResult& result);

// r3pm register --scan-dir: every scan file of the folder against one CAD model.
int RunBatch(const RegisterArgs& args, const RegisterSession& session);

}  // namespace r3pm::cli
