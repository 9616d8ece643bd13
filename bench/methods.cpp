#include "bench/methods.h"

#include <algorithm>
#include <optional>

#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm::bench {
namespace {

constexpr Method kMethods[] = {Method::kR3pm,
                               Method::kR3pmGicp,
                               Method::kIcp,
                               Method::kGicp,
                               Method::kFpfhGicp,
                               Method::kOpen3dRansac050,
                               Method::kOpen3dRansac025,
                               Method::kOpen3dFgr050,
                               Method::kOpen3dFgr025};

// The open3d methods: which global step, at which voxel (of the target's diagonal).
struct Open3dVariant {
  Open3dGlobal global;
  double voxel_fraction;
};

std::optional<Open3dVariant> Open3dVariantOf(Method m) {
  switch (m) {
    case Method::kOpen3dRansac050:
      return Open3dVariant{Open3dGlobal::kRansac, 0.05};
    case Method::kOpen3dRansac025:
      return Open3dVariant{Open3dGlobal::kRansac, 0.025};
    case Method::kOpen3dFgr050:
      return Open3dVariant{Open3dGlobal::kFgr, 0.05};
    case Method::kOpen3dFgr025:
      return Open3dVariant{Open3dGlobal::kFgr, 0.025};
    default:
      return std::nullopt;
  }
}

Points Subsample(const Points& points, Eigen::Index n, uint64_t seed) {
  if (points.cols() <= n) return points;
  const auto indices = RandomIndices(points.cols(), n, seed);
  Points out(3, static_cast<Eigen::Index>(indices.size()));
  for (size_t i = 0; i < indices.size(); ++i)
    out.col(static_cast<Eigen::Index>(i)) = points.col(indices[i]);
  return out;
}

bool Uses(const std::vector<Method>& methods, Method m) {
  return std::find(methods.begin(), methods.end(), m) != methods.end();
}

MethodRun RunR3pm(bool refine, const BenchPair& pair, const PreparedTarget& target,
                  const Registrar& registrar, const MethodSettings& settings,
                  NetWorkspace& workspace, uint64_t seed) {
  RegistrationOptions options = settings.r3pm;
  options.fine.method = refine ? options.fine.method : FineMethod::kNone;
  options.seed = seed;
  PointCloud scan;
  scan.points = pair.source;
  const RegistrationResult r = registrar.Register(scan, *target.cad, options, &workspace);
  MethodRun run;
  run.transform = r.transform;
  // The bench scores every method with the same code afterwards; the registrar's
  // own evaluate stage is part of the product's latency, so it stays in the total.
  run.total_ms = r.times.total_ms;
  run.stages = {{"preprocess", r.times.preprocess_ms}, {"coarse", r.times.coarse_ms}};
  run.stages.push_back({"hypotheses", r.times.hypotheses_ms});
  if (refine) run.stages.push_back({"fine", r.times.fine_ms});
  run.stages.push_back({"evaluate", r.times.evaluate_ms});
  run.verdict = ToString(r.verdict.status);
  run.verdict_score = r.verdict.score;
  run.verdict_margin = r.verdict.margin;
  run.winner = ToString(r.record.winner);
  run.scan_share = r.verification.scan_share;
  run.seen_share = r.verification.visibility ? r.verification.seen_share : -1;
  run.seen_through = r.verification.visibility ? r.verification.seen_through : -1;
  run.tolerance_ratio = r.record.verification_tolerance / r.quality.tau;
  run.hypotheses = r.record.hypotheses;
  if (r.runner_up) run.runner_up = r.runner_up->transform;
  for (const SourceRecord& record : r.record.sources) {
    const std::string name = ToString(record.source);
    auto same = [&](const SourceSpend& spend) { return spend.source == name; };
    auto it = std::find_if(run.sources.begin(), run.sources.end(), same);
    if (it == run.sources.end()) it = run.sources.insert(run.sources.end(), {.source = name});
    it->ms += record.ms;
    it->hypotheses += record.hypotheses;
  }
  return run;
}

MethodRun RunFromIdentity(FineMethod fine, const BenchPair& pair, const PreparedTarget& target,
                          const MethodSettings& settings, uint64_t seed) {
  Stopwatch watch;
  const Points source = Subsample(pair.source, settings.baseline_points, seed);
  FineSettings f = settings.from_identity;
  f.method = fine;
  f.gicp_solver = GicpSolver::kBfgs;  // PCL's GICP, as a user of PCL would run it
  const FineResult r = RefineAlignment(source, *target.fine, Eigen::Matrix4f::Identity(), f);
  MethodRun run;
  run.transform = r.transform.cast<double>();
  run.total_ms = watch.ElapsedMs();
  run.stages = {{"fine", run.total_ms}};
  return run;
}

MethodRun RunFpfhGicp(const BenchPair& pair, const PreparedTarget& target,
                      const MethodSettings& settings, uint64_t seed) {
  Stopwatch watch;
  const FpfhResult global = FpfhRansac(pair.source, *target.fpfh, settings.fpfh, seed);
  Stopwatch fine_watch;
  const Points source = Subsample(pair.source, settings.baseline_points, seed);
  FineSettings f = settings.r3pm.fine;
  f.method = FineMethod::kGicp;
  f.gicp_solver = GicpSolver::kBfgs;  // PCL's pipeline end to end
  const FineResult r = RefineAlignment(source, *target.fine, global.transform.cast<float>(), f);
  MethodRun run;
  run.transform = r.transform.cast<double>();
  run.total_ms = watch.ElapsedMs();
  run.stages = {{"features", global.features_ms},
                {"ransac", global.ransac_ms},
                {"fine", fine_watch.ElapsedMs()}};
  return run;
}

MethodRun RunOpen3d(const Open3dVariant& variant, const BenchPair& pair,
                    const PreparedTarget& target, const MethodSettings& settings, uint64_t seed) {
  Stopwatch watch;
  const Open3dResult r =
      Open3dRegister(variant.global, pair.source, *target.open3d.at(variant.voxel_fraction),
                     settings.open3d, seed);
  MethodRun run;
  run.transform = r.transform;
  run.total_ms = watch.ElapsedMs();
  run.stages = {{"features", r.features_ms}, {"global", r.global_ms}, {"icp", r.icp_ms}};
  return run;
}

}  // namespace

const char* ToString(Method method) {
  switch (method) {
    case Method::kR3pm:
      return "r3pm";
    case Method::kR3pmGicp:
      return "r3pm+gicp";
    case Method::kIcp:
      return "icp";
    case Method::kGicp:
      return "gicp";
    case Method::kFpfhGicp:
      return "fpfh+gicp";
    case Method::kOpen3dRansac050:
      return "open3d-ransac+icp@0.05";
    case Method::kOpen3dRansac025:
      return "open3d-ransac+icp@0.025";
    case Method::kOpen3dFgr050:
      return "open3d-fgr+icp@0.05";
    case Method::kOpen3dFgr025:
      return "open3d-fgr+icp@0.025";
  }
  return "?";
}

Method MethodFromString(const std::string& text) {
  std::string known;
  for (const Method m : kMethods) {
    if (text == ToString(m)) return m;
    known += (known.empty() ? "" : ", ") + std::string(ToString(m));
  }
  throw Error(ErrorCode::kInvalidArgument, "unknown method '" + text + "' (known: " + known + ")");
}

std::vector<Method> AllMethods() {
  return {std::begin(kMethods), std::end(kMethods)};
}

PreparedTarget PrepareTarget(const BenchPair& pair, const std::vector<Method>& methods,
                             const R3pmNet* net, const MethodSettings& settings) {
  PreparedTarget t;
  t.tree = KdTree(pair.target);
  if (Uses(methods, Method::kR3pm) || Uses(methods, Method::kR3pmGicp)) {
    CadLibrarySettings cad;
    cad.network_points = settings.r3pm.points;
    cad.fine = settings.r3pm.fine;
    if (pair.cad_mesh) {
      t.cad = CadLibrary::BuildModel("target", *pair.cad_mesh, net, cad);
    } else {
      PointCloud surface;
      surface.points = pair.target;
      t.cad = CadLibrary::BuildModel("target", surface, 0, net, cad);
    }
  }
  if (Uses(methods, Method::kFpfhGicp) || Uses(methods, Method::kIcp) ||
      Uses(methods, Method::kGicp))
    t.fine = FineTarget::Build(Subsample(pair.target, settings.fine_target_points, 0),
                               settings.r3pm.fine);
  if (Uses(methods, Method::kFpfhGicp)) t.fpfh = FpfhTarget::Build(pair.target, settings.fpfh);
  for (const Method m : methods)
    if (const auto variant = Open3dVariantOf(m);
        variant && !t.open3d.contains(variant->voxel_fraction))
      t.open3d[variant->voxel_fraction] =
          Open3dTarget::Build(pair.target, variant->voxel_fraction, settings.open3d);
  return t;
}

MethodRun RunMethod(Method method, const BenchPair& pair, const PreparedTarget& target,
                    const Registrar& registrar, const MethodSettings& settings,
                    NetWorkspace& workspace, uint64_t seed) {
  try {
    switch (method) {
      case Method::kR3pm:
        return RunR3pm(false, pair, target, registrar, settings, workspace, seed);
      case Method::kR3pmGicp:
        return RunR3pm(true, pair, target, registrar, settings, workspace, seed);
      case Method::kIcp:
        return RunFromIdentity(FineMethod::kIcp, pair, target, settings, seed);
      case Method::kGicp:
        return RunFromIdentity(FineMethod::kGicp, pair, target, settings, seed);
      case Method::kFpfhGicp:
        return RunFpfhGicp(pair, target, settings, seed);
      case Method::kOpen3dRansac050:
      case Method::kOpen3dRansac025:
      case Method::kOpen3dFgr050:
      case Method::kOpen3dFgr025:
        return RunOpen3d(*Open3dVariantOf(method), pair, target, settings, seed);
    }
  } catch (const std::exception& e) {
    MethodRun failed;
    failed.error = e.what();
    return failed;
  }
  throw Error(ErrorCode::kInternal, "unhandled method");
}

}  // namespace r3pm::bench
