#include "r3pm/pipeline/registrar.h"

#include <Eigen/SVD>
#include <algorithm>

#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/inspection/surface_fit.h"
#include "r3pm/pipeline/scan_geometry.h"

namespace r3pm {
namespace {

// Salts so that the three scan subsets are drawn independently from one seed.
constexpr uint64_t kNetworkSalt = 0x6e6574;
constexpr uint64_t kFineSalt = 0x66696e;
constexpr uint64_t kEvaluationSalt = 0x65766c;
constexpr uint64_t kVerificationSalt = 0x766572;
// Scan points the verification score uses: enough for the scan's depth image
// to cover what it saw without holes at the CAD sample's resolution.
constexpr Eigen::Index kVerificationPoints = 4096;
// The surface fit's last trim is at least this many times the scan's noise:
// a scan point that far off the surface is off it, not noisy.
constexpr double kFitFloorNoiseFactor = 3.0;
// The coarse iterations end once one moves no network point by more than this
// (normalized units, unit-sphere CAD): a twentieth of the probes' correspondence
// distance, so the rest would not change what the search finds (docs/TUNING.md).
constexpr float kCoarseConvergedStep = 5e-3f;

Eigen::Matrix4d ScaleMatrix(double s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= s;
  return m;
}

// Products of scales and rotations drift from SO(3) in the last bits; project back
// so that callers always get an exactly rigid transform.
Eigen::Matrix4d ProjectToRigid(const Eigen::Matrix4d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(),
                                        Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  Eigen::Matrix4d out = m;
  out.topLeftCorner<3, 3>() = svd.matrixU() * d * svd.matrixV().transpose();
  out.row(3) << 0, 0, 0, 1;
  return out;
}

// Bigger scans are thinned at random before farthest-point sampling, which is
// O(n * N) and would otherwise dominate the request on million-point scans.
PointCloud SubsampleForNetwork(const PointCloud& cloud, Eigen::Index n, uint64_t seed) {
  constexpr Eigen::Index kFarthestPoolFactor = 8;
  if (cloud.size() > kFarthestPoolFactor * n) {
    return Subsample(Subsample(cloud, kFarthestPoolFactor * n, SubsampleMethod::kRandom, seed), n,
                     SubsampleMethod::kFarthest, seed);
  }
  return Subsample(cloud, n, SubsampleMethod::kFarthest, seed);
}

}  // namespace

Registrar::Registrar(std::shared_ptr<const R3pmNet> net) : net_(std::move(net)) {}

RegistrationResult Registrar::Register(const PointCloud& scan, const CadModel& cad,
                                       const RegistrationOptions& options, NetWorkspace* workspace,
                                       const StageHook& hook) const {
  ValidateOptions(options);
  if (options.coarse == CoarseMethod::kR3pm &&
      (net_ == nullptr || cad.network_features.size() == 0))
    throw Error(
        ErrorCode::kFailedPrecondition,
        "coarse method r3pm needs a network and CAD features; none loaded for '" + cad.id + "'");
  if (options.fine.method != FineMethod::kNone && cad.fine_target == nullptr)
    throw Error(ErrorCode::kFailedPrecondition,
                "CAD model '" + cad.id + "' has no fine-registration target");
  if (options.inspection && cad.surface == nullptr)
    throw Error(ErrorCode::kFailedPrecondition,
                "CAD model '" + cad.id + "' has no surface to inspect against");
  // Errors before the door check name the caller's input; after it, the input has
  // passed every check, so an error inside a stage is the service's own defect and
  // is reported as such, not as a bad request in a stage's internal terms.
  Stage stage = Stage::kPreprocess;
  bool past_door = false;
  auto enter = [&](Stage next) {
    stage = next;
    if (hook) hook(next);
  };
  try {
    const Stopwatch total;
    RegistrationResult result;
    result.cad_id = cad.id;
    result.points_received = scan.size();

    // 2. Preprocess: drop non-finite points, bring the scan into the CAD model's
    // normalized frame (unit conversion, optional initial guess, normalization,
    // centroid alignment), subsample for each stage.
    enter(Stage::kPreprocess);
    Stopwatch watch;
    PointCloud valid;
    valid.points = scan.points;
    result.non_finite_dropped = DropNonFinite(valid);
    const Eigen::Index needed = MinimumScanPoints(options);
    if (valid.size() < needed)
      throw Error(ErrorCode::kFailedPrecondition,
                  "scan has " + std::to_string(valid.size()) + " valid points (" +
                      std::to_string(result.non_finite_dropped) + " non-finite dropped of " +
                      std::to_string(result.points_received) + "); at least " +
                      std::to_string(needed) + " are needed");
    const double s = options.scan_to_cad_scale;
    const double tau_scan =
        options.tolerance ? *options.tolerance : 0.01 * cad.bounding_box_diagonal / s;
    if (!(tau_scan * s <= cad.bounding_box_diagonal))
      throw Error(ErrorCode::kInvalidArgument,
                  "invalid option: tolerance " + std::to_string(tau_scan) +
                      " (scan units) is larger than the CAD model itself (bounding-box diagonal " +
                      std::to_string(cad.bounding_box_diagonal / s) +
                      " in scan units): every point would count as an inlier");
    // pre: scan units -> normalized CAD frame, a similarity.
    // (The initial guess maps scan units to the CAD frame in scan units.)
    Eigen::Matrix4d pre =
        ScaleMatrix(s) * options.initial_guess.value_or(Eigen::Matrix4d::Identity());
    pre = SimilarityMatrix(cad.normalization) * pre;
    const ScanGeometry geometry = CheckScanGeometry(valid.points, pre, !options.initial_guess);
    past_door = true;
    if (!options.initial_guess) {
      // Centroid alignment (in double, before the cast to float): the shift becomes
      // part of `pre` so the result can undo it.
      Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
      shift.topRightCorner<3, 1>() = -geometry.centroid;
      pre = shift * pre;
    }
    PointCloud normalized;
    normalized.points.resize(3, valid.size());
    const Eigen::Matrix3d pre_rotation = pre.topLeftCorner<3, 3>();
    const Eigen::Vector3d pre_translation = pre.topRightCorner<3, 1>();
    for (Eigen::Index i = 0; i < valid.size(); ++i)  // in double: far-out scans keep their shape
      normalized.points.col(i) =
          (pre_rotation * valid.points.col(i).cast<double>() + pre_translation).cast<float>();
    const PointCloud network_source =
        SubsampleForNetwork(normalized, options.points, options.seed ^ kNetworkSalt);
    const PointCloud fine_source = Subsample(normalized, options.fine_points,
                                             SubsampleMethod::kRandom, options.seed ^ kFineSalt);
    const PointCloud verification_source =
        Subsample(normalized, kVerificationPoints, SubsampleMethod::kRandom,
                  options.seed ^ kVerificationSalt);
    const PointCloud evaluation_source = Subsample(
        valid, options.evaluation_points, SubsampleMethod::kRandom, options.seed ^ kEvaluationSalt);
    result.points_used =
        options.coarse == CoarseMethod::kR3pm ? network_source.size() : fine_source.size();
    result.times.preprocess_ms = watch.ElapsedMs();

    // 3. Coarse: R3PM-Net, K iterations of match + weighted Kabsch.
    Eigen::Matrix4f estimate = Eigen::Matrix4f::Identity();
    enter(Stage::kCoarse);
    watch.Restart();
    if (options.coarse == CoarseMethod::kR3pm) {
      NetWorkspace local;
      result.coarse = net_->Register(
          network_source.points, cad.network_points, cad.network_features, options.iterations,
          workspace ? *workspace : local, options.threads, kCoarseConvergedStep);
      estimate = result.coarse.transform;
    }
    result.times.coarse_ms = watch.ElapsedMs();

    // 4. Hypotheses -> verification: starts from every pose source, probed by
    // short GICP runs and scored; the best refined fully (hypotheses/search.h).
    enter(Stage::kHypotheses);
    watch.Restart();
    SearchInput search{
        .scan = fine_source.points, .verification_scan = verification_source.points, .cad = cad};
    search.estimate = estimate;
    const Eigen::Vector3d sensor = options.sensor_position.value_or(Eigen::Vector3d::Zero());
    search.sensor = TransformPoint(pre, sensor).cast<float>();
    search.tau = tau_scan * s * cad.normalization.scale;
    if (result.coarse.source_context.rows() > 0) {
      search.network_source = &network_source.points;
      search.source_context = &result.coarse.source_context;
    }
    search.seed = options.seed;
    search.deadline = options.deadline;
    const SearchResult found =
        SearchHypotheses(search, options.fine, options.hypotheses, [&](SearchPhase phase) {
          enter(phase == SearchPhase::kProbing ? Stage::kHypotheses : Stage::kFine);
        });
    result.fine = found.best.fine;
    estimate = result.fine.transform;
    result.verdict = found.verdict;
    result.verification = found.best.score;
    result.record.winner = found.best.source;
    result.record.hypotheses = found.hypotheses;
    result.record.sources = found.sources;
    result.record.budget_spent = found.budget_spent;
    const double to_scan_units = 1.0 / (cad.normalization.scale * s);
    result.record.verification_tolerance = found.tau * to_scan_units;
    result.record.scan_noise = found.noise.sigma * to_scan_units;
    result.times.hypotheses_ms = found.probe_ms;
    result.times.fine_ms = found.refine_ms;

    // 5. Back to the scan's units: scan -> CAD (CAD units) is N^-1 * estimate * pre;
    // dividing by s expresses the CAD frame in scan units.
    const auto to_scan_frame = [&](const Eigen::Matrix4f& pose) {
      const Eigen::Matrix4d to_cad =
          SimilarityMatrix(cad.normalization.Inverse()) * pose.cast<double>() * pre;
      return ProjectToRigid(ScaleMatrix(1.0 / s) * to_cad);
    };
    result.transform = to_scan_frame(estimate);
    if (found.runner_up)
      result.runner_up = RegistrationResult::Alternative{
          .transform = to_scan_frame(found.runner_up->fine.transform),
          .verification = found.runner_up->score,
          .source = found.runner_up->source};

    // 5b. Before an inspection, the pose is fitted to the exact CAD surface
    // (inspection/surface_fit.h): the fine stage's tolerance is far wider than
    // an inspection's. Evaluated and inspected at that pose; timed as inspect.
    double inspect_ms = 0;
    if (options.inspection) {
      enter(Stage::kInspect);
      watch.Restart();
      const double floor = std::max(InspectionTolerance(*options.inspection, cad.unit, s),
                                    kFitFloorNoiseFactor * result.record.scan_noise);
      const SurfaceFitInput fit{.scan = valid.points,
                                .transform = result.transform,
                                .scan_to_cad_scale = s,
                                .start_trim = tau_scan,
                                .floor_trim = floor,
                                .threads = options.threads};
      result.surface_fit = FitToSurface(fit, *cad.surface);
      result.transform = result.surface_fit->transform;
      inspect_ms = watch.ElapsedMs();
    }

    // 6. Evaluate in CAD units against the dense CAD cloud; report in scan units.
    enter(Stage::kEvaluate);
    watch.Restart();
    Points aligned = TransformPoints(result.transform, evaluation_source.points);
    aligned *= static_cast<float>(s);
    AlignmentQuality q = EvaluateAlignment(
        aligned, cad.evaluation_points, cad.evaluation_tree, tau_scan * s, options.threads,
        cad.chamfer_points.cols() > 0 ? &cad.chamfer_points : nullptr);
    q.tau = tau_scan;
    q.chamfer /= s;
    if (q.inlier_rmse) *q.inlier_rmse /= s;
    result.quality = q;
    result.times.evaluate_ms = watch.ElapsedMs();

    // 7. Inspect: every scan point's deviation from the CAD surface at the final
    // pose, in scan units (inspection/inspection.h), when the request asks.
    if (options.inspection) {
      enter(Stage::kInspect);
      watch.Restart();
      // The verification sample's spacing is the scan's own when the sample is
      // the whole scan; a thinner sample's is wider, so Inspect measures it then.
      const double spacing =
          valid.size() <= kVerificationPoints ? found.noise.spacing * to_scan_units : 0.0;
      const InspectionInput input{.scan = scan.points,
                                  .transform = result.transform,
                                  .scan_to_cad_scale = s,
                                  .registration_tolerance = tau_scan,
                                  .scan_spacing = spacing,
                                  .threads = options.threads};
      result.inspection = Inspect(input, cad, *options.inspection);
      result.times.inspect_ms = inspect_ms + watch.ElapsedMs();
    }
    result.times.total_ms = total.ElapsedMs();
    return result;
  } catch (const Error& e) {
    if (!past_door || e.code() == ErrorCode::kCancelled || e.code() == ErrorCode::kDeadlineExceeded)
      throw;
    throw Error(ErrorCode::kInternal,
                std::string("the ") + ToString(stage) +
                    " stage failed on a scan that passed every input check (" + e.what() +
                    "); please report it with the scan");
  }
}

}  // namespace r3pm
