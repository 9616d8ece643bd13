#include "server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <memory>
#include <vector>

#include "r3pm/common/error.h"
#include "server/bearer_token.h"
#include "server/transport_security.h"

namespace r3pm::server {

namespace {

// Leaves the reflection service out of one server. With a token required it would
// be the one r3pm endpoint open to anyone (besides health, which must be): gRPC
// offers no hook to check a token in front of a service it implements itself.
class WithoutReflection final : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments* /*args*/) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const std::unique_ptr<grpc::ServerBuilderPlugin>& plugin) {
      return dynamic_cast<grpc::reflection::ProtoServerReflectionPlugin*>(plugin.get()) != nullptr;
    });
  }
};

}  // namespace

R3pmServer::R3pmServer(ServerConfig config) : config_(std::move(config)) {
  config_.Resolve();
}

R3pmServer::~R3pmServer() {
  if (server_ && !shut_down_) Shutdown(0.0);
}

void R3pmServer::Start() {
  // Security files first: a wrong one stops the server before any port is bound.
  const std::shared_ptr<grpc::ServerCredentials> credentials = MakeServerCredentials(config_);
  const std::string token = LoadBearerToken(config_);
  const BearerTokenCheck token_check = token.empty() ? BearerTokenCheck() : BearerTokenCheck(token);

  metrics_ = std::make_unique<ServiceMetrics>(
      config_.metrics_address == "off" ? std::string() : config_.metrics_address);
  pool_ = std::make_unique<WorkerPool>(config_.workers);
  service_ = std::make_unique<RegistrationServiceImpl>(config_, *metrics_, *pool_, token_check);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config_.address, credentials, &port_);
  builder.RegisterService(service_.get());
  if (token_check.required()) builder.SetOption(std::make_unique<WithoutReflection>());
  // A gRPC message larger than this is refused by gRPC itself with RESOURCE_EXHAUSTED;
  // scans are meant to arrive in chunks well below it.
  builder.SetMaxReceiveMessageSize(config_.max_message_bytes);
  builder.SetMaxSendMessageSize(config_.max_message_bytes);
  // Keepalive: the server pings idle connections (a production line's stream may be
  // quiet between parts) so that dead peers behind NAT or a load balancer are
  // noticed, and tolerates client pings no more often than the minimum interval.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, config_.keepalive_time_s * 1000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, config_.keepalive_timeout_s * 1000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             config_.min_client_ping_interval_s * 1000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 2);
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0) {
    server_.reset();
    throw Error(ErrorCode::kInvalidArgument,
                "cannot listen for gRPC on '" + config_.address + "' (address in use or invalid)");
  }
  SetServing(false);
  spdlog::info(
      "r3pm-server listening on {} (gRPC port {}, {}{}), metrics on port {}; {} workers, "
      "in-flight limit {}",
      config_.address, port_, TransportDescription(config_),
      token_check.required() ? ", bearer token required, reflection off" : "", metrics_port(),
      config_.workers, config_.max_inflight);
}

void R3pmServer::LoadAssets() {
  SetAssets(LoadServingAssets(config_));
}

void R3pmServer::SetAssets(std::shared_ptr<const ServingAssets> assets) {
  metrics_->SetCadModelsLoaded(assets->cad_library.size());
  metrics_->SetModelInfo(assets->model_version, assets->weights_checksum);
  service_->SetAssets(std::move(assets));
  SetServing(true);
}

void R3pmServer::SetServing(bool serving) {
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  if (!health) return;
  health->SetServingStatus(serving);  // the overall "" service and every named one
  health->SetServingStatus("r3pm.v1.Registration", serving);
}

void R3pmServer::Shutdown(double grace_s) {
  if (shut_down_ || !server_) return;
  shut_down_ = true;
  spdlog::info("shutting down: draining in-flight requests (grace {:.1f} s)", grace_s);
  SetServing(false);
  service_->StartDraining();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::duration_cast<std::chrono::system_clock::duration>(
                            std::chrono::duration<double>(grace_s));
  server_->Shutdown(deadline);  // returns once every call has finished (or was cancelled)
  server_->Wait();
  pool_.reset();
  spdlog::info("shut down");
}

int R3pmServer::metrics_port() const {
  return metrics_ ? metrics_->port() : 0;
}

int RunServer(const ServerConfig& config) {
  // Block the stop signals in every thread (gRPC's and ours inherit the mask) and
  // wait for them here, so that shutdown runs on this thread, not in a handler.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  R3pmServer server(config);
  try {
    server.Start();
    server.LoadAssets();
  } catch (const std::exception& e) {
    spdlog::critical("cannot start: {}", e.what());
    return 1;
  }
  spdlog::info("serving");
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  spdlog::info("received {}", signal_number == SIGTERM ? "SIGTERM" : "SIGINT");
  server.Shutdown(config.shutdown_grace_s);
  return 0;
}

}  // namespace r3pm::server
