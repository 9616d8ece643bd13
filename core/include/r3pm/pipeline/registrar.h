#pragma once
// The registration pipeline of docs/ARCHITECTURE.md §2, steps 2-7: preprocess
// the scan, coarse alignment with R3PM-Net, hypotheses -> verification with
// GICP, back to the scan's units, quality figures and the verdict; on request the
// inspection of the aligned scan. Thread-safe and stateless per call: one Registrar
// serves every worker of a server.

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/hypotheses/search.h"
#include "r3pm/hypotheses/settings.h"
#include "r3pm/inspection/inspection.h"
#include "r3pm/inspection/surface_fit.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/net/r3pm_net.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm {

enum class CoarseMethod { kNone, kR3pm };
const char* ToString(CoarseMethod method);
CoarseMethod CoarseMethodFromString(const std::string& text);  // "r3pm" | "none"

// Options of one request; every default is what the service uses when a client
// sends nothing.
struct RegistrationOptions {
  CoarseMethod coarse = CoarseMethod::kR3pm;
  int iterations = 5;  // at most K coarse iterations (1..50), fewer once the estimate stops moving
  Eigen::Index points = 512;              // N source points for the network (16..8192)
  Eigen::Index fine_points = 1024;        // source points for GICP
  Eigen::Index evaluation_points = 8192;  // scan points scored by the quality figures
  FineSettings fine;                // method gicp|icp|none and its settings (normalized units)
  HypothesisSettings hypotheses;    // step 4: pose sources, budget, verdict thresholds
  std::optional<double> tolerance;  // tau in scan units; default 1 % of the CAD bbox diagonal
  uint64_t seed = 0;                // subsampling seed: same seed + input -> same result
  // Factor converting scan coordinates into CAD units (1 = same unit).
  double scan_to_cad_scale = 1.0;
  // An initial scan -> CAD pose in scan units (e.g. the fixture's nominal pose).
  // Without it the scan is centroid-aligned to the CAD model first.
  std::optional<Eigen::Matrix4d> initial_guess;
  // Where the sensor was, in the scan's frame and units; without it, the scan
  // frame's origin (where depth cameras and most scanners put it).
  std::optional<Eigen::Vector3d> sensor_position;
  // When the answer is no longer wanted: caps the hypotheses' budget.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  // Step 7: every scan point's deviation from the CAD surface at the final pose
  // (inspection/inspection.h), that pose first fitted to the surface itself
  // (inspection/surface_fit.h). Absent: no inspection, and it costs nothing.
  std::optional<InspectionSettings> inspection;
  int threads = 1;  // explicit thread budget of this call
};

// Throws r3pm::Error (kInvalidArgument) naming the first option out of range.
void ValidateOptions(const RegistrationOptions& options);

enum class Stage { kPreprocess, kCoarse, kHypotheses, kFine, kEvaluate, kInspect };
const char* ToString(Stage stage);

// Called before each stage, and again before every GICP run of the hypotheses
// and fine stages so that a request that is no longer wanted stops inside it too
// (kInspect comes twice: before the surface fit, which precedes kEvaluate, and
// before the inspection itself); may throw
// (e.g. r3pm::Error kDeadlineExceeded or kCancelled) to abandon the request.
using StageHook = std::function<void(Stage)>;

struct StageTimes {
  // hypotheses: proposing and probing starts; fine: the finalists' full refinement and score;
  // inspect: the surface fit and the inspection, 0 when the request asked for none.
  double preprocess_ms = 0, coarse_ms = 0, hypotheses_ms = 0, fine_ms = 0, evaluate_ms = 0,
         inspect_ms = 0, total_ms = 0;
};

struct RegistrationResult {
  std::string cad_id;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // scan -> CAD frame, in scan units
  AlignmentQuality quality;                                 // distances in scan units
  Eigen::Index points_received = 0;
  Eigen::Index non_finite_dropped = 0;
  Eigen::Index points_used = 0;  // points that entered the network (or GICP with coarse none)
  StageTimes times;
  CoarseResult coarse;             // diagnostics, normalized units
  FineResult fine;                 // diagnostics, normalized units
  Verdict verdict;                 // aligned, ambiguous or rejected, with score and margin
  VerificationScore verification;  // the winner's score and its two sides
  // Ambiguous or not, the best pose of a different placement, when one was found.
  struct Alternative {
    Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // scan -> CAD frame, in scan units
    VerificationScore verification;
    HypothesisSource source = HypothesisSource::kNetwork;
  };
  std::optional<Alternative> runner_up;
  // What the hypotheses stage did: which source found the winner, how many
  // starts each probed and in how long, whether the budget ended it.
  struct HypothesesRecord {
    HypothesisSource winner = HypothesisSource::kNetwork;
    int hypotheses = 0;
    std::vector<SourceRecord> sources;
    bool budget_spent = false;
    double verification_tolerance = 0;  // scan units: the score's tau (adapted to the noise)
    double scan_noise = 0;              // scan units: EstimateScanNoise's sigma
  } record;
  // The deviations from the CAD surface, when options.inspection asked for them,
  // and the fit to that surface that gave `transform` first (scan units).
  std::optional<InspectionReport> inspection;
  std::optional<SurfaceFitResult> surface_fit;
};

// The fewest valid scan points a request may have: GICP fits each point's
// covariance to its 20 nearest neighbours (FineSettings::covariance_neighbors).
inline constexpr Eigen::Index kMinScanPoints = 20;

// kMinScanPoints, or more when the fine settings need more neighbours.
Eigen::Index MinimumScanPoints(const RegistrationOptions& options);

class Registrar {
 public:
  // `net` may be null: then only CoarseMethod::kNone is available.
  explicit Registrar(std::shared_ptr<const R3pmNet> net);

  // Registers `scan` (any units; non-finite points are dropped and counted) to `cad`.
  // `workspace` holds reusable scratch memory (one per worker); may be null.
  RegistrationResult Register(const PointCloud& scan, const CadModel& cad,
                              const RegistrationOptions& options, NetWorkspace* workspace = nullptr,
                              const StageHook& hook = {}) const;

  const R3pmNet* net() const { return net_.get(); }

 private:
  std::shared_ptr<const R3pmNet> net_;
};

}  // namespace r3pm
