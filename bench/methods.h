#pragma once
// The methods r3pm-bench compares, all run on the same pairs in one process:
//   r3pm        R3PM-Net alone (the product with refinement off)
//   r3pm+gicp   the product: R3PM-Net, then GICP
//   icp, gicp   PCL ICP / GICP from the identity pose
//   fpfh+gicp   PCL FPFH + SampleConsensusPrerejective on voxel-downsampled
//               clouds, then the product's GICP
//   open3d-ransac+icp@V, open3d-fgr+icp@V
//               Open3D's tutorial recipe: FPFH, RANSAC on feature matches or Fast
//               Global Registration, point-to-plane ICP, on clouds downsampled with
//               a voxel of V times the target's bounding-box diagonal (V = 0.05,
//               0.025)
// Work that depends only on the CAD side (network features, GICP covariances,
// FPFH of the model) is done before the clock starts, as a deployment does once
// per model.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_pair.h"
#include "bench/fpfh_ransac.h"
#include "bench/open3d_baselines.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm::bench {

enum class Method {
  kR3pm,
  kR3pmGicp,
  kIcp,
  kGicp,
  kFpfhGicp,
  kOpen3dRansac050,  // open3d-ransac+icp@0.05
  kOpen3dRansac025,  // open3d-ransac+icp@0.025
  kOpen3dFgr050,     // open3d-fgr+icp@0.05
  kOpen3dFgr025,     // open3d-fgr+icp@0.025
};
const char* ToString(Method method);
Method MethodFromString(const std::string& text);  // throws naming the known methods
std::vector<Method> AllMethods();

struct MethodSettings {
  RegistrationOptions r3pm;  // the service's defaults
  // From identity the classical methods need a wide correspondence radius to have
  // any basin at all; 0.5 of the model radius is as generous as is sensible.
  FineSettings from_identity = [] {
    FineSettings f;
    f.max_correspondence_distance = 0.5;
    f.max_iterations = 50;
    return f;
  }();
  Eigen::Index baseline_points = 2048;  // source points given to icp / gicp / fpfh+gicp
  Eigen::Index fine_target_points = 4096;
  FpfhSettings fpfh;
  Open3dSettings open3d;
};

// The CAD side of one pair.
struct PreparedTarget {
  std::shared_ptr<const CadModel> cad;     // for r3pm (network features cached)
  std::shared_ptr<const FineTarget> fine;  // GICP/ICP target (covariances cached)
  std::shared_ptr<const FpfhTarget> fpfh;  // only when fpfh+gicp runs
  // By voxel fraction, for the open3d methods that run (two share each).
  std::map<double, std::shared_ptr<const Open3dTarget>> open3d;
  KdTree tree;  // on the full target, for the scores
};

PreparedTarget PrepareTarget(const BenchPair& pair, const std::vector<Method>& methods,
                             const R3pmNet* net, const MethodSettings& settings);

struct StageTime {
  std::string stage;
  double ms = 0;
};

// What one pose source of the hypotheses stage took in one registration (all
// its runs together).
struct SourceSpend {
  std::string source;
  double ms = 0;
  int hypotheses = 0;
};

struct MethodRun {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // source -> target
  double total_ms = 0;
  std::vector<StageTime> stages;
  std::string error;  // non-empty: the method threw; scored as a failure at identity
  // r3pm methods: the verdict ("aligned", "ambiguous", "rejected"), its score
  // and margin, and the pose source that found the result.
  std::string verdict, winner;
  double verdict_score = 0, verdict_margin = 0;
  // The winner's two sides, and the verification tolerance over the requested one.
  double scan_share = 0, seen_share = 0, seen_through = 0, tolerance_ratio = 0;
  int hypotheses = 0;
  // r3pm methods: the best placement other than the answer, source -> target,
  // when the search found one (an ambiguous verdict returns both).
  std::optional<Eigen::Matrix4d> runner_up;
  std::vector<SourceSpend> sources;  // r3pm methods, in the order they first ran
};

// `workspace` is reused across pairs, as a server worker reuses its own.
MethodRun RunMethod(Method method, const BenchPair& pair, const PreparedTarget& target,
                    const Registrar& registrar, const MethodSettings& settings,
                    NetWorkspace& workspace, uint64_t seed);

}  // namespace r3pm::bench
