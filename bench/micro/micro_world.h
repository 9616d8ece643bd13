#pragma once
// What every micro-benchmark measures on, built once per process: the shipped
// model (the seeded architecture only when the file is missing), the bundled
// angle bracket CAD part and its sample scan, and per N the inputs of each stage
// as the server would produce them.

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "r3pm/net/features.h"
#include "r3pm/net/param_net.h"
#include "r3pm/net/r3pm_net.h"
#include "r3pm/pipeline/cad_library.h"

namespace r3pm::micro {

// Every stage runs with the server's default budget of one thread per request,
// so its figures compare with the single-thread SGEMM peak.
inline constexpr int kThreads = 1;
inline constexpr int kCoarseIterations = 5;  // RegistrationOptions' default K

// One N: the CAD model built with M = N network points, and N scan points in its
// normalized frame.
struct StageInputs {
  std::shared_ptr<const CadModel> cad;
  Points source;           // farthest-point subsample, as the network sees it
  Points fine_source;      // random subsample, as GICP sees it
  Eigen::Matrix4f coarse;  // the network's estimate: where GICP starts
};

class MicroWorld {
 public:
  // Throws r3pm::Error when the CAD part or the scan cannot be read.
  MicroWorld();

  const R3pmNet& net() const { return *net_; }
  std::shared_ptr<const R3pmNet> shared_net() const { return net_; }
  const PhiNet& phi() const { return phi_; }
  const ParamNet& param() const { return param_; }
  // "path (version, checksum)", or a warning that the seeded weights are in use.
  const std::string& model_description() const { return model_description_; }
  bool untrained() const { return untrained_; }

  const std::filesystem::path& cad_dir() const { return cad_dir_; }
  const PointCloud& scan() const { return scan_; }

  // Built on first use; benchmarks run one at a time, so no locking.
  const StageInputs& Inputs(Eigen::Index n);

 private:
  std::shared_ptr<const R3pmNet> net_;
  PhiNet phi_;
  ParamNet param_;
  std::string model_description_;
  bool untrained_ = false;
  std::filesystem::path cad_dir_;
  TriangleMesh cad_mesh_;
  PointCloud scan_;
  std::map<Eigen::Index, std::unique_ptr<StageInputs>> inputs_;
};

}  // namespace r3pm::micro
