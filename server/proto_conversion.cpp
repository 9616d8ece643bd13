#include "server/proto_conversion.h"

#include <cmath>
#include <string>

#include "server/status_mapping.h"

namespace r3pm::server {

namespace {

[[noreturn]] void BadOption(const std::string& message) {
  throw RequestError(grpc::StatusCode::INVALID_ARGUMENT, message);
}

FineMethod FineFromProto(v1::FineMethod method) {
  switch (method) {
    case v1::FINE_METHOD_UNSPECIFIED:
    case v1::FINE_METHOD_GICP:
      return FineMethod::kGicp;
    case v1::FINE_METHOD_ICP:
      return FineMethod::kIcp;
    case v1::FINE_METHOD_NONE:
      return FineMethod::kNone;
    default:
      BadOption("options.refine has unknown value " + std::to_string(method));
  }
}

CoarseMethod CoarseFromProto(v1::CoarseMethod method) {
  switch (method) {
    case v1::COARSE_METHOD_UNSPECIFIED:
    case v1::COARSE_METHOD_R3PM:
      return CoarseMethod::kR3pm;
    case v1::COARSE_METHOD_NONE:
      return CoarseMethod::kNone;
    default:
      BadOption("options.coarse_method has unknown value " + std::to_string(method));
  }
}

Eigen::Matrix4d TransformFromProto(const v1::Transform& transform, const char* field) {
  if (transform.matrix_size() != 16) {
    BadOption(std::string(field) + " has " + std::to_string(transform.matrix_size()) +
              " values, expected 16 (a row-major 4x4 matrix)");
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = transform.matrix(4 * r + c);
  if (!m.allFinite()) BadOption(std::string(field) + " contains NaN or Inf");
  if (!m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9)) {
    BadOption(std::string(field) + " is not a rigid transform: its last row must be 0 0 0 1");
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if (!(r.transpose() * r).isIdentity(1e-4) || r.determinant() < 0) {
    BadOption(std::string(field) +
              " is not a rigid transform: its upper-left 3x3 block is not a "
              "rotation (orthonormal, determinant +1)");
  }
  return m;
}

void ToProto(const Eigen::Matrix4d& m, v1::Transform* out) {
  out->clear_matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out->add_matrix(m(r, c));
}

}  // namespace

v1::LengthUnit ToProto(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return v1::LENGTH_UNIT_MILLIMETRE;
    case LengthUnit::kCentimetre:
      return v1::LENGTH_UNIT_CENTIMETRE;
    case LengthUnit::kMetre:
      return v1::LENGTH_UNIT_METRE;
    case LengthUnit::kInch:
      return v1::LENGTH_UNIT_INCH;
  }
  return v1::LENGTH_UNIT_UNSPECIFIED;
}

LengthUnit FromProto(v1::LengthUnit unit, LengthUnit fallback) {
  switch (unit) {
    case v1::LENGTH_UNIT_UNSPECIFIED:
      return fallback;
    case v1::LENGTH_UNIT_MILLIMETRE:
      return LengthUnit::kMillimetre;
    case v1::LENGTH_UNIT_CENTIMETRE:
      return LengthUnit::kCentimetre;
    case v1::LENGTH_UNIT_METRE:
      return LengthUnit::kMetre;
    case v1::LENGTH_UNIT_INCH:
      return LengthUnit::kInch;
    default:
      BadOption("header.unit has unknown value " + std::to_string(unit));
  }
}

LengthUnit ScanUnit(const v1::ScanHeader& header, const CadModel& cad) {
  return FromProto(header.unit(), cad.unit);
}

RegistrationOptions OptionsFromHeader(const v1::ScanHeader& header, const CadModel& cad,
                                      int threads) {
  const v1::RegistrationOptions& in = header.options();
  RegistrationOptions options;
  if (in.iterations() != 0) options.iterations = in.iterations();
  if (in.points() != 0) options.points = in.points();
  if (!std::isfinite(in.tolerance()) || in.tolerance() < 0) {
    BadOption("options.tolerance is " + std::to_string(in.tolerance()) +
              "; it must be a positive distance in the scan's unit, or 0 for the default");
  }
  if (in.tolerance() > 0) options.tolerance = in.tolerance();
  options.fine.method = FineFromProto(in.refine());
  options.coarse = CoarseFromProto(in.coarse_method());
  options.seed = in.seed();
  if (in.has_initial_guess()) {
    options.initial_guess = TransformFromProto(in.initial_guess(), "options.initial_guess");
  }
  options.scan_to_cad_scale = UnitScale(ScanUnit(header, cad), cad.unit);
  options.threads = threads;
  ValidateOptions(options);
  return options;
}

void FillResult(const RegistrationResult& result, LengthUnit scan_unit,
                v1::RegistrationResult* out) {
  out->set_cad_id(result.cad_id);
  ToProto(result.transform, out->mutable_transform());
  const AlignmentQuality& q = result.quality;
  out->set_fitness(q.fitness);
  out->set_inlier_rmse_defined(q.inlier_rmse.has_value());
  out->set_inlier_rmse(q.inlier_rmse.value_or(0.0));
  out->set_chamfer_distance(q.chamfer);
  out->set_tolerance(q.tau);
  out->set_inlier_count(static_cast<uint64_t>(q.inliers));
  out->set_points_received(static_cast<uint64_t>(result.points_received));
  out->set_non_finite_dropped(static_cast<uint64_t>(result.non_finite_dropped));
  out->set_points_used(static_cast<uint64_t>(result.points_used));
  out->set_unit(ToProto(scan_unit));
  v1::StageTimes* times = out->mutable_stage_times();
  times->set_preprocess_ms(result.times.preprocess_ms);
  times->set_coarse_ms(result.times.coarse_ms);
  times->set_fine_ms(result.times.fine_ms);
  times->set_evaluate_ms(result.times.evaluate_ms);
  times->set_pipeline_ms(result.times.total_ms);
}

}  // namespace r3pm::server
