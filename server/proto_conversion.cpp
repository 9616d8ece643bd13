#include "server/proto_conversion.h"

#include <cmath>
#include <set>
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

// The proto's numbering is the core's, shifted past UNSPECIFIED.
HypothesisSource SourceFromProto(int source, const std::string& field) {
  if (source < 1 || source > kHypothesisSourceCount)
    BadOption(field + " has unknown value " + std::to_string(source));
  return static_cast<HypothesisSource>(source - 1);
}

v1::HypothesisSource ToProto(HypothesisSource source) {
  return static_cast<v1::HypothesisSource>(static_cast<int>(source) + 1);
}

v1::VerdictStatus ToProto(VerdictStatus status) {
  switch (status) {
    case VerdictStatus::kAligned:
      return v1::VERDICT_STATUS_ALIGNED;
    case VerdictStatus::kAmbiguous:
      return v1::VERDICT_STATUS_AMBIGUOUS;
    case VerdictStatus::kRejected:
      return v1::VERDICT_STATUS_REJECTED;
  }
  return v1::VERDICT_STATUS_UNSPECIFIED;
}

HypothesisSettings HypothesesFromProto(const v1::HypothesisOptions& in,
                                       HypothesisSettings settings) {
  // 0 keeps the server's default; anything else must be a finite number in range (Validate).
  const auto set = [](double v, const char* field, double& out) {
    if (!std::isfinite(v))
      BadOption(std::string("options.hypotheses.") + field + " is not a finite number");
    if (v != 0) out = v;
  };
  set(in.budget_ms(), "budget_ms", settings.budget_ms);
  set(in.accept_score(), "accept_score", settings.accept_score);
  set(in.ambiguity_margin(), "ambiguity_margin", settings.ambiguity_margin);
  if (in.sources_size() > 0) {
    settings.sources = SourceBit(HypothesisSource::kNetwork);
    for (int i = 0; i < in.sources_size(); ++i)
      settings.sources |= SourceBit(
          SourceFromProto(in.sources(i), "options.hypotheses.sources[" + std::to_string(i) + "]"));
  }
  return settings;
}

void ToProto(const Eigen::Matrix4d& m, v1::Transform* out) {
  out->clear_matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out->add_matrix(m(r, c));
}

// The core checks ranges and order (ValidateInspectionSettings); here only what
// the wire adds: a bound on the list, and 0 meaning "the default".
InspectionSettings InspectionFromProto(const v1::InspectionOptions& in) {
  constexpr int kMaxBands = 16;
  if (in.bands_size() > kMaxBands)
    BadOption("options.inspection.bands has " + std::to_string(in.bands_size()) +
              " entries; at most " + std::to_string(kMaxBands));
  InspectionSettings settings;
  settings.bands.assign(in.bands().begin(), in.bands().end());
  const auto optional = [](double v, const char* field) -> std::optional<double> {
    if (!std::isfinite(v) || v < 0)
      BadOption(std::string("options.inspection.") + field + " is " + std::to_string(v) +
                "; it must be a positive distance in the scan's unit, or 0 for the default");
    return v > 0 ? std::optional<double>(v) : std::nullopt;
  };
  settings.tolerance = optional(in.tolerance(), "tolerance");
  settings.max_deviation = optional(in.max_deviation(), "max_deviation");
  settings.per_point = in.return_deviations();
  return settings;
}

void FillInspection(const InspectionReport& report, v1::Inspection* out) {
  out->set_reference(report.reference == SurfaceKind::kMesh ? v1::INSPECTION_REFERENCE_MESH
                                                            : v1::INSPECTION_REFERENCE_POINTS);
  out->set_inspected_points(report.inspected);
  out->set_unrelated_points(report.unrelated);
  out->set_max_deviation(report.max_deviation);
  const DeviationStatistics& d = report.deviation;
  out->set_deviation_mean(d.mean);
  out->set_deviation_std(d.std);
  out->set_deviation_min(d.min);
  out->set_deviation_max(d.max);
  out->set_deviation_p50(d.p50);
  out->set_deviation_p90(d.p90);
  out->set_deviation_p95(d.p95);
  out->set_deviation_p99(d.p99);
  for (const BandShare& band : report.bands) {
    v1::ToleranceBand* b = out->add_bands();
    b->set_limit(band.limit);
    b->set_points(band.points);
    b->set_share(band.share);
  }
  out->set_tolerance(report.tolerance);
  out->set_out_of_tolerance_points(report.out_of_tolerance);
  out->set_coverage(report.coverage);
  out->set_coverage_radius(report.coverage_radius);
  if (!report.deviations.empty()) {
    // Packed little-endian float32, as the points came (x86-64 is little-endian).
    static_assert(sizeof(float) == 4);
    out->set_deviations_f32(reinterpret_cast<const char*>(report.deviations.data()),
                            report.deviations.size() * sizeof(float));
  }
}

v1::CandidateStage ToProto(CandidateStage stage) {
  switch (stage) {
    case CandidateStage::kPrunedBySize:
      return v1::CANDIDATE_STAGE_PRUNED_BY_SIZE;
    case CandidateStage::kPrunedByShape:
      return v1::CANDIDATE_STAGE_PRUNED_BY_SHAPE;
    case CandidateStage::kNotReached:
      return v1::CANDIDATE_STAGE_NOT_REACHED;
    case CandidateStage::kRegistered:
      return v1::CANDIDATE_STAGE_REGISTERED;
    case CandidateStage::kFailed:
      return v1::CANDIDATE_STAGE_FAILED;
  }
  return v1::CANDIDATE_STAGE_UNSPECIFIED;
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
                                      const RegistrationOptions& defaults) {
  const v1::RegistrationOptions& in = header.options();
  RegistrationOptions options = defaults;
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
  options.hypotheses = HypothesesFromProto(in.hypotheses(), defaults.hypotheses);
  if (in.has_sensor_position()) {
    const v1::Vector3& p = in.sensor_position();
    options.sensor_position = Eigen::Vector3d(p.x(), p.y(), p.z());
    if (!options.sensor_position->allFinite())
      BadOption("options.sensor_position contains NaN or Inf");
  }
  if (in.has_inspection()) options.inspection = InspectionFromProto(in.inspection());
  options.scan_to_cad_scale = UnitScale(ScanUnit(header, cad), cad.unit);
  ValidateOptions(options);
  return options;
}

IdentificationOptions IdentificationFromHeader(const v1::ScanHeader& header,
                                               const CadLibrary& library,
                                               const RegistrationOptions& defaults) {
  if (!header.cad_id().empty())
    BadOption(
        "header.cad_id is set; IdentifyPart finds the part itself (list the models "
        "to choose from in header.candidate_cad_ids, or leave it empty for all)");
  if (header.options().has_inspection())
    BadOption(
        "options.inspection is for Register and RegisterStream: inspect the scan there "
        "once IdentifyPart has named its part");
  IdentificationOptions options;
  options.candidates.assign(header.candidate_cad_ids().begin(), header.candidate_cad_ids().end());
  // Empty and repeated ids are the request's mistake, not unknown models: say so
  // before looking any up.
  std::set<std::string> listed;
  for (size_t i = 0; i < options.candidates.size(); ++i) {
    const std::string& id = options.candidates[i];
    if (id.empty()) BadOption("header.candidate_cad_ids[" + std::to_string(i) + "] is empty");
    if (!listed.insert(id).second)
      BadOption("header.candidate_cad_ids[" + std::to_string(i) + "] '" + id.substr(0, 64) +
                "' is listed twice");
  }
  // The service's ranges (the proto's), tighter than the core's.
  const v1::IdentificationOptions& in = header.identification();
  constexpr int kMaxShortlist = 64;
  constexpr double kMaxBudgetMs = 60'000;
  if (in.shortlist() < 0 || in.shortlist() > kMaxShortlist)
    BadOption("identification.shortlist is " + std::to_string(in.shortlist()) + "; it must be 1.." +
              std::to_string(kMaxShortlist) + ", or 0 for the default");
  if (in.shortlist() != 0) options.shortlist = in.shortlist();
  if (!std::isfinite(in.budget_ms()) || in.budget_ms() < 0 || in.budget_ms() > kMaxBudgetMs)
    BadOption("identification.budget_ms is " + std::to_string(in.budget_ms()) +
              "; it must be a time in ms up to " + std::to_string(static_cast<int>(kMaxBudgetMs)) +
              ", or 0 for the default");
  if (in.budget_ms() != 0) options.budget_ms = in.budget_ms();
  // Every candidate's registration reads the same options; the scan's unit
  // (unspecified: the candidates' own) must be one for all of them.
  const std::vector<std::string> ids =
      options.candidates.empty() ? library.ids() : options.candidates;
  ValidateIdentificationOptions(options);
  const CadModel* first = nullptr;
  for (const std::string& id : ids) {
    const CadModel& cad = library.Get(id);
    if (!first) {
      first = &cad;
    } else if (header.unit() == v1::LENGTH_UNIT_UNSPECIFIED && cad.unit != first->unit) {
      BadOption("the candidates' CAD models are in different units (" + first->id + ": " +
                ToString(first->unit) + ", " + cad.id + ": " + ToString(cad.unit) +
                "); set header.unit");
    }
  }
  if (!first)
    throw RequestError(grpc::StatusCode::FAILED_PRECONDITION, "the CAD library holds no model");
  options.registration = OptionsFromHeader(header, *first, defaults);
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
  times->set_hypotheses_ms(result.times.hypotheses_ms);
  times->set_fine_ms(result.times.fine_ms);
  times->set_evaluate_ms(result.times.evaluate_ms);
  times->set_inspect_ms(result.times.inspect_ms);
  times->set_pipeline_ms(result.times.total_ms);
  if (result.inspection) FillInspection(*result.inspection, out->mutable_inspection());

  v1::Verdict* verdict = out->mutable_verdict();
  verdict->set_status(ToProto(result.verdict.status));
  verdict->set_score(result.verdict.score);
  verdict->set_margin(result.verdict.margin);
  verdict->set_scan_share(result.verification.scan_share);
  verdict->set_seen_share(result.verification.seen_share);
  verdict->set_seen_through(result.verification.seen_through);
  verdict->set_visibility(result.verification.visibility);
  if (result.runner_up) {
    v1::Alternative* alternative = out->mutable_runner_up();
    ToProto(result.runner_up->transform, alternative->mutable_transform());
    alternative->set_score(result.runner_up->verification.score);
    alternative->set_source(ToProto(result.runner_up->source));
  }
  v1::HypothesesRecord* record = out->mutable_hypotheses();
  record->set_winner(ToProto(result.record.winner));
  record->set_tried(static_cast<uint32_t>(result.record.hypotheses));
  record->set_budget_spent(result.record.budget_spent);
  record->set_verification_tolerance(result.record.verification_tolerance);
  record->set_scan_noise(result.record.scan_noise);
  for (const SourceRecord& source : result.record.sources) {
    v1::SourceTime* time = record->add_sources();
    time->set_source(ToProto(source.source));
    time->set_hypotheses(static_cast<uint32_t>(source.hypotheses));
    time->set_ms(source.ms);
  }
}

void FillIdentification(const IdentificationResult& result, LengthUnit scan_unit,
                        v1::IdentificationResult* out) {
  out->set_cad_id(result.cad_id.value_or(""));
  out->set_prune_ms(result.prune_ms);
  out->set_register_ms(result.register_ms);
  out->set_unit(ToProto(scan_unit));
  for (const CandidateResult& candidate : result.candidates) {
    v1::IdentificationCandidate* c = out->add_candidates();
    c->set_cad_id(candidate.cad_id);
    c->set_stage(ToProto(candidate.stage));
    c->set_shape_distance(candidate.shape_distance);
    c->set_failure(candidate.failure);
    if (candidate.registration) {
      const RegistrationResult& r = *candidate.registration;
      c->set_score(r.verdict.score);
      c->set_verdict(ToProto(r.verdict.status));
      ToProto(r.transform, c->mutable_transform());
      c->set_fitness(r.quality.fitness);
    }
  }
}

}  // namespace r3pm::server
