#include "server/registration_service.h"

#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>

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

// Deadlines and cancellation are honoured between pipeline stages and between the
// fine stage's GICP runs: a request that is no longer wanted frees its worker
// within one run (milliseconds), not at the end of a retry.
void CheckStillWanted(grpc::CallbackServerContext* context, const char* stage) {
  if (std::chrono::system_clock::now() > context->deadline()) {
    throw Error(ErrorCode::kDeadlineExceeded,
                std::string("deadline exceeded at the ") + stage + " stage");
  }
  if (context->IsCancelled()) {
    throw Error(ErrorCode::kCancelled,
                std::string("the client cancelled the request at the ") + stage + " stage");
  }
}

// "VERDICT_STATUS_ALIGNED" -> "aligned": the log's words are the CLI's.
std::string VerdictName(v1::VerdictStatus status) {
  std::string name = v1::VerdictStatus_Name(status);
  name = name.substr(name.rfind('_') + 1);
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

// HYPOTHESIS_SOURCE_PLANE_FACES -> "plane-faces".
std::string SourceName(v1::HypothesisSource source) {
  const int index = static_cast<int>(source) - 1;
  return index >= 0 && index < kHypothesisSourceCount
             ? ToString(static_cast<HypothesisSource>(index))
             : "unknown";
}

// "ipv4:10.1.2.3:40112" -> "ipv4:10.1.2.3": one machine's connections count together.
std::string PeerHost(const std::string& peer) {
  const size_t colon = peer.rfind(':');
  if (colon == std::string::npos || colon + 1 == peer.size()) return peer;
  const bool port = peer.find_first_not_of("0123456789", colon + 1) == std::string::npos;
  return port ? peer.substr(0, colon) : peer;
}

grpc::Status NotReady() {
  return {grpc::StatusCode::UNAVAILABLE,
          "the server is still loading its model and CAD library; retry shortly"};
}

}  // namespace

RegistrationServiceImpl::RegistrationServiceImpl(const ServerConfig& config,
                                                 ServiceMetrics& metrics, WorkerPool& pool,
                                                 BearerTokenCheck token_check)
    : config_(config),
      metrics_(metrics),
      pool_(pool),
      token_check_(token_check),
      uploads_(UploadLimits{config.upload_idle_timeout, config.upload_time_limit}) {}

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

grpc::Status RegistrationServiceImpl::Authenticate(const grpc::CallbackServerContext& context,
                                                   const char* method) {
  if (!token_check_.required()) return grpc::Status::OK;
  const std::string host = PeerHost(context.peer());
  const auto now = std::chrono::steady_clock::now();
  {
    const std::lock_guard lock(auth_mutex_);
    const auto it = auth_failures_.find(host);
    if (it != auth_failures_.end() && now - it->second.window_start < kAuthFailureWindow &&
        it->second.count >= kMaxAuthFailures) {
      metrics_.CountAuthFailure(method);
      const auto wait = std::chrono::duration_cast<std::chrono::seconds>(
          kAuthFailureWindow - (now - it->second.window_start));
      return {grpc::StatusCode::UNAUTHENTICATED,
              "too many calls with a wrong or missing token from this address (" +
                  std::to_string(kMaxAuthFailures) + " within " +
                  std::to_string(kAuthFailureWindow.count()) + " s); retry in " +
                  std::to_string(wait.count() + 1) + " s"};
    }
  }
  grpc::Status status = token_check_.Check(context.client_metadata());
  if (status.ok()) return status;
  metrics_.CountAuthFailure(method);
  const std::lock_guard lock(auth_mutex_);
  if (auth_failures_.size() > 10000) {  // bounded: forget addresses whose window ended
    std::erase_if(auth_failures_, [&](const auto& entry) {
      return now - entry.second.window_start >= kAuthFailureWindow;
    });
  }
  AuthFailures& failures = auth_failures_[host];
  if (now - failures.window_start >= kAuthFailureWindow) failures = {now, 0};
  ++failures.count;
  return status;
}

grpc::Status RegistrationServiceImpl::Admit(const grpc::CallbackServerContext& context,
                                            const char* method, std::string* client) {
  // Before anything else: a caller without the token learns nothing about the
  // server's state, not even whether it is loading or full.
  if (grpc::Status auth = Authenticate(context, method); !auth.ok()) return auth;
  if (draining_) {
    return {grpc::StatusCode::UNAVAILABLE,
            "the server is shutting down; send the request to another replica"};
  }
  if (!assets()) return NotReady();
  const std::string host = PeerHost(context.peer());
  const std::lock_guard lock(peers_mutex_);
  int& open = open_uploads_[host];
  if (open >= config_.max_uploads_per_peer) {
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "this client already has " + std::to_string(open) +
                " calls open (the server's limit per client address, --max-uploads-per-peer); "
                "finish or cancel one first"};
  }
  ++open;
  metrics_.AddOpenCalls(1);
  *client = host;
  return grpc::Status::OK;
}

void RegistrationServiceImpl::CloseUpload(const std::string& client) {
  const std::lock_guard lock(peers_mutex_);
  const auto it = open_uploads_.find(client);
  if (it == open_uploads_.end()) return;
  metrics_.AddOpenCalls(-1);
  if (--it->second <= 0) open_uploads_.erase(it);
}

grpc::Status RegistrationServiceImpl::Reserve(grpc::CallbackServerContext* context) {
  if (inflight_.fetch_add(1) >= config_.max_inflight) {
    inflight_.fetch_sub(1);
    // gRPC's retry pushback: about the time the queue takes to drain, spread by
    // up to +-25 % so that rejected clients do not all come back at once.
    const double queue_ms = mean_process_ms_.load() * config_.max_inflight / pool_.size();
    const double spread = 0.75 + 0.5 * static_cast<double>(next_request_number_.load() % 97) / 96.0;
    const auto pushback = static_cast<int64_t>(std::clamp(queue_ms * spread, 10.0, 10'000.0));
    if (context) context->AddTrailingMetadata("grpc-retry-pushback-ms", std::to_string(pushback));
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

RegistrationOptions RegistrationServiceImpl::DefaultOptions() const {
  RegistrationOptions options;
  options.threads = config_.threads_per_request;
  options.hypotheses.budget_ms = config_.hypothesis_budget_ms;
  return options;
}

namespace {

// Ids travel in log lines and in error messages (gRPC metadata): they stay short.
constexpr size_t kMaxIdLength = 256;
// More candidates than any library a line runs; the list travels in one header.
constexpr int kMaxCandidates = 4096;

void CheckIdLength(const std::string& field, const std::string& value) {
  if (value.size() > kMaxIdLength)
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "header." + field + " has " + std::to_string(value.size()) +
                           " characters; at most " + std::to_string(kMaxIdLength));
}

}  // namespace

void RegistrationServiceImpl::CheckHeader(const v1::ScanHeader& header,
                                          const v1::RegistrationResult*) const {
  if (header.cad_id().empty()) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT, "header.cad_id is empty");
  }
  CheckIdLength("cad_id", header.cad_id());
  CheckIdLength("request_id", header.request_id());
  const auto loaded = assets();
  const CadModel& cad = loaded->cad_library.Get(header.cad_id());
  OptionsFromHeader(header, cad, DefaultOptions());
}

void RegistrationServiceImpl::CheckHeader(const v1::ScanHeader& header,
                                          const v1::IdentificationResult*) const {
  CheckIdLength("request_id", header.request_id());
  if (header.candidate_cad_ids_size() > kMaxCandidates)
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "header.candidate_cad_ids has " +
                           std::to_string(header.candidate_cad_ids_size()) + " entries; at most " +
                           std::to_string(kMaxCandidates));
  for (int i = 0; i < header.candidate_cad_ids_size(); ++i)
    CheckIdLength("candidate_cad_ids[" + std::to_string(i) + "]", header.candidate_cad_ids(i));
  IdentificationFromHeader(header, assets()->cad_library, DefaultOptions());
}

grpc::Status RegistrationServiceImpl::Process(ScanJob& job, grpc::CallbackServerContext* context,
                                              NetWorkspace& workspace,
                                              v1::RegistrationResult* out) {
  const double queue_ms = MsSince(job.started) - job.receive_ms;
  try {
    CheckStillWanted(context, "preprocess");
    const auto loaded = assets();
    const CadModel& cad = loaded->cad_library.Get(job.header.cad_id());
    RegistrationOptions options = OptionsFromHeader(job.header, cad, DefaultOptions());
    // The call's deadline caps the hypotheses' budget (an unset one is far off).
    const auto to_deadline = context->deadline() - std::chrono::system_clock::now();
    if (to_deadline < std::chrono::hours(1))
      options.deadline =
          std::chrono::steady_clock::now() +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(to_deadline);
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
    ObserveRegistration(result);
    // A running mean (last ~20 requests) for the retry pushback; lost updates
    // between workers do not matter for an estimate.
    mean_process_ms_.store(0.95 * mean_process_ms_.load() + 0.05 * result.times.total_ms);
    return grpc::Status::OK;
  } catch (...) {
    return StatusFromException(std::current_exception());
  }
}

grpc::Status RegistrationServiceImpl::Process(ScanJob& job, grpc::CallbackServerContext* context,
                                              NetWorkspace& workspace,
                                              v1::IdentificationResult* out) {
  const double queue_ms = MsSince(job.started) - job.receive_ms;
  try {
    CheckStillWanted(context, "preprocess");
    const auto loaded = assets();
    IdentificationOptions options =
        IdentificationFromHeader(job.header, loaded->cad_library, DefaultOptions());
    const auto to_deadline = context->deadline() - std::chrono::system_clock::now();
    if (to_deadline < std::chrono::hours(1))
      options.registration.deadline =
          std::chrono::steady_clock::now() +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(to_deadline);
    const StageHook hook = [context](Stage stage) { CheckStillWanted(context, ToString(stage)); };
    const IdentificationResult result =
        Identify(*loaded->registrar, job.cloud, loaded->cad_library, options, &workspace, hook);
    // A copy: ids() returns a temporary vector, so a reference would dangle.
    const std::string unit_model =
        options.candidates.empty() ? loaded->cad_library.ids().front() : options.candidates.front();
    FillIdentification(result, ScanUnit(job.header, loaded->cad_library.Get(unit_model)), out);
    out->set_request_id(job.header.request_id());
    out->set_model_version(loaded->model_version);
    out->set_points_received(static_cast<uint64_t>(job.cloud.size()));
    out->set_receive_ms(job.receive_ms);
    out->set_queue_ms(queue_ms);
    out->set_total_ms(MsSince(job.started));
    metrics_.ObserveStage("receive", job.receive_ms);
    metrics_.ObserveStage("queue", queue_ms);
    // Stage times only: a wrong candidate's poor fitness and rejection are how
    // identification works, not the line's registration quality.
    for (const CandidateResult& candidate : result.candidates)
      if (candidate.registration) metrics_.ObserveStages(candidate.registration->times);
    mean_process_ms_.store(0.95 * mean_process_ms_.load() + 0.05 * result.total_ms);
    return grpc::Status::OK;
  } catch (...) {
    return StatusFromException(std::current_exception());
  }
}

void RegistrationServiceImpl::ObserveRegistration(const RegistrationResult& result) {
  metrics_.ObserveStages(result.times);
  metrics_.ObserveFitness(result.cad_id, result.quality.fitness);
  metrics_.ObserveVerdict(ToString(result.verdict.status), ToString(result.record.winner),
                          result.record.hypotheses);
}

void RegistrationServiceImpl::Record(const char* method, const grpc::Status& status,
                                     const v1::ScanHeader& header, uint64_t points,
                                     double latency_ms, const v1::RegistrationResult* result,
                                     const std::string& peer) {
  RecordLine(method, status, header, points, latency_ms, peer, [&](RequestLogLine& line) {
    if (!status.ok() || !result) return;
    line.fitness = result->fitness();
    if (result->has_verdict()) {
      line.verdict = VerdictName(result->verdict().status());
      line.verdict_score = result->verdict().score();
      line.winner = SourceName(result->hypotheses().winner());
    }
  });
}

void RegistrationServiceImpl::Record(const char* method, const grpc::Status& status,
                                     const v1::ScanHeader& header, uint64_t points,
                                     double latency_ms, const v1::IdentificationResult* result,
                                     const std::string& peer) {
  RecordLine(method, status, header, points, latency_ms, peer, [&](RequestLogLine& line) {
    if (!status.ok() || !result) return;
    // The line names the part found, and the verdict of its registration.
    line.cad_id = result->cad_id();
    line.verdict = result->cad_id().empty() ? "unknown" : "identified";
    if (result->candidates_size() > 0 &&
        result->candidates(0).stage() == v1::CANDIDATE_STAGE_REGISTERED) {
      line.fitness = result->candidates(0).fitness();
      line.verdict_score = result->candidates(0).score();
    }
  });
}

void RegistrationServiceImpl::RecordLine(const char* method, const grpc::Status& status,
                                         const v1::ScanHeader& header, uint64_t points,
                                         double latency_ms, const std::string& peer,
                                         const std::function<void(RequestLogLine&)>& fill) {
  const char* code = v1::StatusCodeName(status.error_code());
  metrics_.ObserveRequest(method, code, latency_ms / 1e3);
  if (points > 0) metrics_.ObserveScanPoints(points);
  // A client can cause these at any rate: the metrics count each, the log samples.
  std::optional<uint64_t> suppressed = 0;
  if (status.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED)
    suppressed = rejection_log_.Admit();
  if (status.error_code() == grpc::StatusCode::UNAUTHENTICATED) suppressed = auth_log_.Admit();
  if (!suppressed) return;
  RequestLogLine line;
  line.suppressed = *suppressed;
  line.method = method;
  line.request_id = header.request_id();
  line.cad_id = header.cad_id();
  line.peer = peer;
  line.points = points;
  line.status = code;
  line.message = status.error_message();
  line.latency_ms = latency_ms;
  fill(line);
  LogRequest(line);
}

grpc::ServerReadReactor<v1::ScanChunk>* RegistrationServiceImpl::Register(
    grpc::CallbackServerContext* context, v1::RegistrationResult* response) {
  return new RegisterReactor(*this, context, response);
}

grpc::ServerReadReactor<v1::ScanChunk>* RegistrationServiceImpl::IdentifyPart(
    grpc::CallbackServerContext* context, v1::IdentificationResult* response) {
  return new IdentifyReactor(*this, context, response);
}

grpc::ServerBidiReactor<v1::ScanChunk, v1::RegistrationResult>*
RegistrationServiceImpl::RegisterStream(grpc::CallbackServerContext* context) {
  return new StreamReactor(*this, context);
}

std::shared_ptr<const ServingAssets> RegistrationServiceImpl::UnaryAssets(
    const grpc::CallbackServerContext& context, const char* method,
    grpc::ServerUnaryReactor* reactor) {
  grpc::Status status = Authenticate(context, method);
  std::shared_ptr<const ServingAssets> loaded;
  if (status.ok()) {
    loaded = assets();
    if (!loaded) status = NotReady();
  }
  // Answers are immediate: the latency recorded is that of the check.
  RecordLine(method, status, v1::ScanHeader(), 0, 0.0, context.peer(), [](RequestLogLine&) {});
  if (!status.ok()) reactor->Finish(status);
  return loaded;
}

grpc::ServerUnaryReactor* RegistrationServiceImpl::ListCadModels(
    grpc::CallbackServerContext* context, const v1::ListCadModelsRequest* /*request*/,
    v1::ListCadModelsResponse* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = UnaryAssets(*context, "ListCadModels", reactor);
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
  const auto loaded = UnaryAssets(*context, "GetServerInfo", reactor);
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
