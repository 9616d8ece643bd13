#include "server/registration_service.h"

#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include "r3pm/common/stopwatch.h"
#include "r3pm/v1/status_name.h"
#include "server/proto_conversion.h"
#include "server/scan_reactors.h"
#include "server/status_mapping.h"

namespace r3pm::server {

namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Deadlines and cancellation are honoured between pipeline stages: a stage, once
// started, runs to its end (tens of milliseconds), then the request gives up.
void CheckStillWanted(grpc::CallbackServerContext* context, const char* before) {
  if (std::chrono::system_clock::now() > context->deadline()) {
    throw Error(ErrorCode::kDeadlineExceeded,
                std::string("deadline exceeded before the ") + before + " stage");
  }
  if (context->IsCancelled()) {
    throw Error(ErrorCode::kCancelled,
                std::string("the client cancelled the request before the ") + before + " stage");
  }
}

grpc::Status NotReady() {
  return {grpc::StatusCode::UNAVAILABLE,
          "the server is still loading its model and CAD library; retry shortly"};
}

}  // namespace

RegistrationServiceImpl::RegistrationServiceImpl(const ServerConfig& config,
                                                 ServiceMetrics& metrics, WorkerPool& pool,
                                                 BearerTokenCheck token_check)
    : config_(config), metrics_(metrics), pool_(pool), token_check_(token_check) {}

RegistrationServiceImpl::~RegistrationServiceImpl() = default;

void RegistrationServiceImpl::SetAssets(std::shared_ptr<const ServingAssets> assets) {
  std::lock_guard lock(assets_mutex_);
  assets_ = std::move(assets);
}

std::shared_ptr<const ServingAssets> RegistrationServiceImpl::assets() const {
  std::lock_guard lock(assets_mutex_);
  return assets_;
}

void RegistrationServiceImpl::StartDraining() {
  draining_ = true;
  std::lock_guard lock(streams_mutex_);
  for (StreamReactor* stream : streams_) stream->Drain();
}

void RegistrationServiceImpl::AddStream(StreamReactor* stream) {
  std::lock_guard lock(streams_mutex_);
  streams_.insert(stream);
}

void RegistrationServiceImpl::RemoveStream(StreamReactor* stream) {
  std::lock_guard lock(streams_mutex_);
  streams_.erase(stream);
}

grpc::Status RegistrationServiceImpl::Authenticate(
    const grpc::CallbackServerContext& context) const {
  return token_check_.Check(context.client_metadata());
}

grpc::Status RegistrationServiceImpl::Admit(const grpc::CallbackServerContext& context) {
  // Before anything else: a caller without the token learns nothing about the
  // server's state, not even whether it is loading or full.
  if (grpc::Status auth = Authenticate(context); !auth.ok()) return auth;
  if (draining_) {
    return {grpc::StatusCode::UNAVAILABLE,
            "the server is shutting down; send the request to another replica"};
  }
  if (!assets()) return NotReady();
  if (inflight_.fetch_add(1) >= config_.max_inflight) {
    inflight_.fetch_sub(1);
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "the server is at its limit of " + std::to_string(config_.max_inflight) +
                " requests in flight; retry later or use another replica"};
  }
  metrics_.AddInflight(1);
  return grpc::Status::OK;
}

void RegistrationServiceImpl::Release() {
  inflight_.fetch_sub(1);
  metrics_.AddInflight(-1);
}

void RegistrationServiceImpl::AssignRequestId(v1::ScanHeader& header) {
  if (!header.request_id().empty()) return;
  header.set_request_id("r3pm-" + std::to_string(::getpid()) + "-" +
                        std::to_string(next_request_number_.fetch_add(1)));
}

void RegistrationServiceImpl::CheckHeader(const v1::ScanHeader& header) const {
  if (header.cad_id().empty()) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT, "header.cad_id is empty");
  }
  const auto loaded = assets();
  const CadModel& cad = loaded->cad_library.Get(header.cad_id());
  OptionsFromHeader(header, cad, config_.threads_per_request);
}

grpc::Status RegistrationServiceImpl::Process(ScanJob& job, grpc::CallbackServerContext* context,
                                              NetWorkspace& workspace,
                                              v1::RegistrationResult* out) {
  const double queue_ms = MsSince(job.started) - job.receive_ms;
  try {
    CheckStillWanted(context, "preprocess");
    const auto loaded = assets();
    const CadModel& cad = loaded->cad_library.Get(job.header.cad_id());
    const RegistrationOptions options =
        OptionsFromHeader(job.header, cad, config_.threads_per_request);
    const StageHook hook = [context](Stage stage) { CheckStillWanted(context, ToString(stage)); };
    const RegistrationResult result =
        loaded->registrar->Register(job.cloud, cad, options, &workspace, hook);
    FillResult(result, ScanUnit(job.header, cad), out);
    out->set_request_id(job.header.request_id());
    out->set_model_version(loaded->model_version);
    out->set_scan_index(job.scan_index);
    v1::StageTimes* times = out->mutable_stage_times();
    times->set_receive_ms(job.receive_ms);
    times->set_queue_ms(queue_ms);
    times->set_total_ms(MsSince(job.started));
    metrics_.ObserveStage("receive", job.receive_ms);
    metrics_.ObserveStage("queue", queue_ms);
    metrics_.ObserveStages(result.times);
    metrics_.ObserveFitness(result.cad_id, result.quality.fitness);
    return grpc::Status::OK;
  } catch (...) {
    return StatusFromException(std::current_exception());
  }
}

void RegistrationServiceImpl::Record(const char* method, const grpc::Status& status,
                                     const v1::ScanHeader& header, uint64_t points,
                                     double latency_ms, const v1::RegistrationResult* result,
                                     const std::string& peer) {
  const char* code = v1::StatusCodeName(status.error_code());
  metrics_.ObserveRequest(method, code, latency_ms / 1e3);
  if (points > 0) metrics_.ObserveScanPoints(points);
  RequestLogLine line;
  line.method = method;
  line.request_id = header.request_id();
  line.cad_id = header.cad_id();
  line.peer = peer;
  line.points = points;
  line.status = code;
  line.message = status.error_message();
  line.latency_ms = latency_ms;
  if (status.ok() && result) line.fitness = result->fitness();
  LogRequest(line);
}

grpc::ServerReadReactor<v1::ScanChunk>* RegistrationServiceImpl::Register(
    grpc::CallbackServerContext* context, v1::RegistrationResult* response) {
  return new RegisterReactor(*this, context, response);
}

grpc::ServerBidiReactor<v1::ScanChunk, v1::RegistrationResult>*
RegistrationServiceImpl::RegisterStream(grpc::CallbackServerContext* context) {
  return new StreamReactor(*this, context);
}

std::shared_ptr<const ServingAssets> RegistrationServiceImpl::UnaryAssets(
    const grpc::CallbackServerContext& context, grpc::ServerUnaryReactor* reactor) const {
  if (grpc::Status auth = Authenticate(context); !auth.ok()) {
    reactor->Finish(auth);
    return nullptr;
  }
  auto loaded = assets();
  if (!loaded) reactor->Finish(NotReady());
  return loaded;
}

grpc::ServerUnaryReactor* RegistrationServiceImpl::ListCadModels(
    grpc::CallbackServerContext* context, const v1::ListCadModelsRequest* /*request*/,
    v1::ListCadModelsResponse* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = UnaryAssets(*context, reactor);
  if (!loaded) return reactor;
  for (const std::string& id : loaded->cad_library.ids()) {
    const CadModel& cad = loaded->cad_library.Get(id);
    v1::CadModelInfo* info = response->add_models();
    info->set_cad_id(cad.id);
    info->set_unit(ToProto(cad.unit));
    info->set_bounding_box_diagonal(cad.bounding_box_diagonal);
    info->set_mesh_triangles(static_cast<uint64_t>(cad.mesh_triangles));
    info->set_source_file(cad.source.filename().string());
    info->set_symmetry_rotations(static_cast<uint32_t>(cad.symmetry.transforms.size()));
    if (cad.symmetry.revolution_axis)
      for (int k = 0; k < 3; ++k) info->add_turned_axis((*cad.symmetry.revolution_axis)(k));
  }
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* RegistrationServiceImpl::GetServerInfo(
    grpc::CallbackServerContext* context, const v1::GetServerInfoRequest* /*request*/,
    v1::ServerInfo* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = UnaryAssets(*context, reactor);
  if (!loaded) return reactor;
  response->set_model_version(loaded->model_version);
  response->set_weights_checksum(loaded->weights_checksum);
  const Architecture& arch = loaded->net->architecture();
  v1::ModelArchitecture* a = response->mutable_architecture();
  a->set_variant(arch.variant);
  for (int w : arch.phi_widths) a->add_feature_widths(w);
  a->set_global_feature(ToString(arch.global_feature));
  for (int w : arch.param_widths) a->add_param_widths(w);
  for (int w : arch.param_head) a->add_param_head_widths(w);
  a->set_sinkhorn_iterations(arch.sinkhorn_iterations);
  v1::BuildInfo* build = response->mutable_build();
  build->set_version(R3PM_VERSION);
#ifdef __clang__
  build->set_compiler("clang " __clang_version__);
#else
  build->set_compiler("GCC " __VERSION__);
#endif
  build->set_build_type(R3PM_BUILD_TYPE);
  build->set_grpc_version(grpc::Version());
  v1::CadLibrarySummary* library = response->mutable_cad_library();
  library->set_model_count(static_cast<uint32_t>(loaded->cad_library.size()));
  for (const std::string& id : loaded->cad_library.ids()) library->add_cad_ids(id);
  library->set_directory(loaded->cad_dir.string());
  for (const auto& problem : loaded->cad_library.problems()) {
    library->add_load_problems(problem.file.filename().string() + ": " + problem.reason);
  }
  v1::ServerLimits* limits = response->mutable_limits();
  limits->set_max_scan_points(config_.max_scan_points);
  limits->set_max_message_bytes(static_cast<uint64_t>(config_.max_message_bytes));
  limits->set_max_inflight(static_cast<uint32_t>(config_.max_inflight));
  limits->set_workers(static_cast<uint32_t>(pool_.size()));
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

}  // namespace r3pm::server
