#include <algorithm>
#include <cctype>
#include <cmath>

#include "r3pm/common/error.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm {

const char* ToString(CoarseMethod method) {
  return method == CoarseMethod::kR3pm ? "r3pm" : "none";
}

CoarseMethod CoarseMethodFromString(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "r3pm") return CoarseMethod::kR3pm;
  if (t == "none") return CoarseMethod::kNone;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown coarse method '" + text + "' (expected r3pm or none)");
}

const char* ToString(Stage stage) {
  switch (stage) {
    case Stage::kPreprocess:
      return "preprocess";
    case Stage::kCoarse:
      return "coarse";
    case Stage::kHypotheses:
      return "hypotheses";
    case Stage::kFine:
      return "fine";
    case Stage::kEvaluate:
      return "evaluate";
    case Stage::kInspect:
      return "inspect";
  }
  return "?";
}

namespace {

void Require(bool ok, const std::string& what) {
  if (!ok) throw Error(ErrorCode::kInvalidArgument, "invalid option: " + what);
}

}  // namespace

Eigen::Index MinimumScanPoints(const RegistrationOptions& options) {
  const bool gicp = options.fine.method == FineMethod::kGicp;
  return std::max<Eigen::Index>(kMinScanPoints, gicp ? options.fine.covariance_neighbors : 0);
}

void ValidateOptions(const RegistrationOptions& o) {
  Require(o.iterations >= 1 && o.iterations <= 50,
          "iterations must be in [1, 50], got " + std::to_string(o.iterations));
  Require(o.points >= 16 && o.points <= 8192,
          "points must be in [16, 8192], got " + std::to_string(o.points));
  Require(o.fine_points >= MinimumScanPoints(o) && o.fine_points <= 65536,
          "fine_points must be in [" + std::to_string(MinimumScanPoints(o)) + ", 65536], got " +
              std::to_string(o.fine_points));
  Require(o.evaluation_points >= 16 && o.evaluation_points <= 1 << 20,
          "evaluation_points must be in [16, 1048576], got " + std::to_string(o.evaluation_points));
  Require(o.threads >= 1 && o.threads <= 256,
          "threads must be in [1, 256], got " + std::to_string(o.threads));
  if (o.tolerance)
    Require(std::isfinite(*o.tolerance) && *o.tolerance > 0,
            "tolerance must be a positive finite distance, got " + std::to_string(*o.tolerance));
  Require(std::isfinite(o.scan_to_cad_scale) && o.scan_to_cad_scale > 0,
          "scan_to_cad_scale must be positive and finite");
  Require(
      std::isfinite(o.fine.max_correspondence_distance) && o.fine.max_correspondence_distance > 0,
      "fine max_correspondence_distance must be positive");
  Require(o.fine.max_iterations >= 1 && o.fine.max_iterations <= 1000,
          "fine max_iterations must be in [1, 1000]");
  o.hypotheses.Validate();
  if (o.sensor_position)
    Require(o.sensor_position->allFinite(), "sensor_position has non-finite entries");
  if (o.inspection) {
    try {
      ValidateInspectionSettings(*o.inspection);
    } catch (const Error& e) {
      Require(false, e.what());
    }
  }
  if (o.initial_guess) {
    const Eigen::Matrix4d& g = *o.initial_guess;
    Require(g.allFinite(), "initial_guess has non-finite entries");
    const Eigen::Matrix3d r = g.topLeftCorner<3, 3>();
    Require((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-3 && r.determinant() > 0,
            "initial_guess is not a rigid transform (its rotation block is not orthonormal with "
            "det +1)");
    Require(g.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9),
            "initial_guess last row must be 0 0 0 1");
  }
}

}  // namespace r3pm
