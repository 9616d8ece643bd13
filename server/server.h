#pragma once
// One running r3pm server: the gRPC endpoint (registration service, health,
// reflection), the metrics endpoint and the worker pool. main() and the tests
// drive it the same way: Start, LoadAssets, ..., Shutdown.

#include <grpcpp/server.h>

#include <memory>
#include <string>

#include "server/config.h"
#include "server/registration_service.h"

namespace r3pm::server {

class R3pmServer {
 public:
  explicit R3pmServer(ServerConfig config);
  ~R3pmServer();  // Shutdown() if still running
  R3pmServer(const R3pmServer&) = delete;
  R3pmServer& operator=(const R3pmServer&) = delete;

  // Binds both ports and starts answering: NOT_SERVING, every registration
  // UNAVAILABLE, until SetAssets. Throws r3pm::Error when a port cannot be bound.
  void Start();
  // Loads the model and CAD library the config names, then serves (health SERVING).
  void LoadAssets();
  void SetAssets(std::shared_ptr<const ServingAssets> assets);

  // Stops accepting calls, lets in-flight ones finish for up to `grace_s`
  // seconds (then cancels them), and stops the workers.
  void Shutdown(double grace_s);

  int port() const { return port_; }
  int metrics_port() const;
  const ServerConfig& config() const { return config_; }

 private:
  void SetServing(bool serving);

  ServerConfig config_;
  std::unique_ptr<ServiceMetrics> metrics_;
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<RegistrationServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  bool shut_down_ = false;
};

// main()'s body: logs, serves until SIGTERM or SIGINT, drains, returns the exit code.
int RunServer(const ServerConfig& config);

}  // namespace r3pm::server
