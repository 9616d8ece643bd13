#pragma once
// How every client command connects: target address, channel arguments and the
// gRPC service config (load balancing, retries). One place, so `register`, `load`
// and the health poller behave the same.

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

namespace r3pm::client {

struct ConnectionSettings {
  std::string target = "localhost:50051";  // host:port, or a resolver URI (dns:///, ipv4:...)
  // "pick_first" (gRPC's default) or "round_robin" over every address the target
  // resolves to, e.g. ipv4:127.0.0.1:50051,127.0.0.1:50052.
  std::string load_balancing = "pick_first";
  // Retry on UNAVAILABLE (a replica that went away) with this many attempts in
  // total; 1 disables retries. Registration is idempotent, so retrying is safe.
  int max_attempts = 1;
};

// The service config JSON for `settings` (exposed for tests).
std::string ServiceConfigJson(const ConnectionSettings& settings);

// A new channel with a short reconnect backoff: a command-line client (and a
// health poll on a server that is still starting) should not sit out gRPC's
// default backoff of up to two minutes.
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionSettings& settings);

}  // namespace r3pm::client
