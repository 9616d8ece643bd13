#pragma once
// The r3pm.v1.Registration service on gRPC's callback API. gRPC's threads only
// receive and assemble scans; the pipeline runs on the bounded WorkerPool, so a
// burst of uploads cannot start more registrations than there are workers.
// A call is admitted when it starts (the token first, UNAUTHENTICATED; then
// UNAVAILABLE before the assets are loaded or while draining; RESOURCE_EXHAUSTED
// beyond the open uploads one peer may hold). A scan takes an in-flight slot only
// once it has arrived whole (RESOURCE_EXHAUSTED beyond the in-flight limit), so
// uploads that stall hold no capacity; the UploadWatchdog ends them.

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "r3pm/v1/registration.grpc.pb.h"
#include "server/bearer_token.h"
#include "server/config.h"
#include "server/log_limiter.h"
#include "server/request_log.h"
#include "server/service_metrics.h"
#include "server/serving_assets.h"
#include "server/upload_watchdog.h"
#include "server/worker_pool.h"

namespace r3pm::server {

// One scan, assembled and waiting for (or running on) a worker.
struct ScanJob {
  v1::ScanHeader header;
  PointCloud cloud;
  uint64_t scan_index = 0;
  double receive_ms = 0;                          // first message to last point
  std::chrono::steady_clock::time_point started;  // first message
};

class StreamReactor;

inline constexpr int kMaxAuthFailures = 50;
inline constexpr std::chrono::seconds kAuthFailureWindow{60};

class RegistrationServiceImpl final : public v1::Registration::CallbackService {
 public:
  RegistrationServiceImpl(const ServerConfig& config, ServiceMetrics& metrics, WorkerPool& pool,
                          BearerTokenCheck token_check = {});
  ~RegistrationServiceImpl() override;

  // Makes the service ready; until then every call gets UNAVAILABLE.
  void SetAssets(std::shared_ptr<const ServingAssets> assets);
  // New calls get UNAVAILABLE; open RegisterStreams end after their current scan.
  void StartDraining();

  grpc::ServerReadReactor<v1::ScanChunk>* Register(grpc::CallbackServerContext* context,
                                                   v1::RegistrationResult* response) override;
  grpc::ServerBidiReactor<v1::ScanChunk, v1::RegistrationResult>* RegisterStream(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* ListCadModels(grpc::CallbackServerContext* context,
                                          const v1::ListCadModelsRequest* request,
                                          v1::ListCadModelsResponse* response) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context,
                                          const v1::GetServerInfoRequest* request,
                                          v1::ServerInfo* response) override;
  grpc::ServerReadReactor<v1::ScanChunk>* IdentifyPart(grpc::CallbackServerContext* context,
                                                       v1::IdentificationResult* response) override;

  // --- used by the reactors ---
  // OK when the call carries the token (or none is required), else UNAUTHENTICATED,
  // counted by method. A client address with kMaxAuthFailures failures within
  // kAuthFailureWindow is refused without a check until the window ends.
  grpc::Status Authenticate(const grpc::CallbackServerContext& context, const char* method);
  // Authenticate, readiness, and one more open call for the client's address: OK
  // (then CloseUpload(*client) when the call is done; the address is kept by the
  // caller, since gRPC may forget a finished call's peer) or the status to refuse
  // the call with.
  grpc::Status Admit(const grpc::CallbackServerContext& context, const char* method,
                     std::string* client);
  void CloseUpload(const std::string& client);
  // An in-flight slot for a complete scan: OK (then Release once it is answered)
  // or RESOURCE_EXHAUSTED, with a grpc-retry-pushback-ms trailer on `context`
  // when given (a unary call's answer; a stream's scan fails on its own).
  grpc::Status Reserve(grpc::CallbackServerContext* context);
  void Release();
  UploadWatchdog& uploads() { return uploads_; }
  std::shared_ptr<const ServingAssets> assets() const;
  // The unary methods' preamble: the assets, or null after finishing `reactor`
  // with UNAUTHENTICATED or UNAVAILABLE (not loaded yet).
  std::shared_ptr<const ServingAssets> UnaryAssets(const grpc::CallbackServerContext& context,
                                                   const char* method,
                                                   grpc::ServerUnaryReactor* reactor);
  bool draining() const { return draining_.load(); }
  uint64_t max_scan_points() const { return config_.max_scan_points; }
  WorkerPool& pool() { return pool_; }
  // Rejects a header early (unknown cad_id, bad options), before its points arrive.
  // What a request gets where its header sets nothing: the server's configuration.
  RegistrationOptions DefaultOptions() const;
  // The second argument picks the call: a registration's header names its
  // cad_id, an identification's its candidates.
  void CheckHeader(const v1::ScanHeader& header, const v1::RegistrationResult* = nullptr) const;
  void CheckHeader(const v1::ScanHeader& header, const v1::IdentificationResult*) const;
  // Runs the pipeline (or the identification) for `job` on a worker and fills
  // `out`. Never throws.
  grpc::Status Process(ScanJob& job, grpc::CallbackServerContext* context, NetWorkspace& workspace,
                       v1::RegistrationResult* out);
  grpc::Status Process(ScanJob& job, grpc::CallbackServerContext* context, NetWorkspace& workspace,
                       v1::IdentificationResult* out);
  // Metrics and the one log line of a finished request (or stream scan).
  void Record(const char* method, const grpc::Status& status, const v1::ScanHeader& header,
              uint64_t points, double latency_ms, const v1::RegistrationResult* result,
              const std::string& peer);
  void Record(const char* method, const grpc::Status& status, const v1::ScanHeader& header,
              uint64_t points, double latency_ms, const v1::IdentificationResult* result,
              const std::string& peer);
  // Gives a header without request_id one ("r3pm-<pid>-<n>").
  void AssignRequestId(v1::ScanHeader& header);
  void AddStream(StreamReactor* stream);
  void RemoveStream(StreamReactor* stream);

 private:
  // The common part of both Records: metrics, sampling, and the line `fill`
  // completes with what the answer says (absent for failures).
  void RecordLine(const char* method, const grpc::Status& status, const v1::ScanHeader& header,
                  uint64_t points, double latency_ms, const std::string& peer,
                  const std::function<void(RequestLogLine&)>& fill);
  // The pipeline's stage times, the fitness and the verdict of one registration.
  void ObserveRegistration(const RegistrationResult& result);

  ServerConfig config_;
  ServiceMetrics& metrics_;
  WorkerPool& pool_;
  const BearerTokenCheck token_check_;
  mutable std::mutex assets_mutex_;
  std::shared_ptr<const ServingAssets> assets_;
  std::atomic<int> inflight_{0};
  std::atomic<double> mean_process_ms_{50.0};
  std::atomic<bool> draining_{false};
  std::atomic<uint64_t> next_request_number_{1};
  std::mutex streams_mutex_;
  std::set<StreamReactor*> streams_;
  struct AuthFailures {
    std::chrono::steady_clock::time_point window_start;
    int count = 0;
  };
  std::mutex auth_mutex_;
  std::map<std::string, AuthFailures> auth_failures_;  // by client address
  LogLimiter rejection_log_, auth_log_;
  std::mutex peers_mutex_;
  std::map<std::string, int> open_uploads_;  // by peer address without its port
  UploadWatchdog uploads_;
};

}  // namespace r3pm::server
