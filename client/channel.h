#pragma once
// How every client command connects: target address, channel arguments, the
// gRPC service config (load balancing, retries), TLS and the bearer token. One
// place, so `register`, `load` and the health poller behave the same.

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

namespace CLI {
class App;
}

namespace r3pm::client {

struct ConnectionSettings {
  std::string target = "localhost:50051";  // host:port, or a resolver URI (dns:///, ipv4:...)
  // "pick_first" (gRPC's default) or "round_robin" over every address the target
  // resolves to, e.g. ipv4:127.0.0.1:50051,127.0.0.1:50052.
  std::string load_balancing = "pick_first";
  // Retry on UNAVAILABLE (a replica that went away) with this many attempts in
  // total; 1 disables retries. Registration is idempotent, so retrying is safe.
  int max_attempts = 1;

  // TLS, when `tls` is set or any of the TLS fields is. The server's certificate
  // is verified against tls_ca_file (gRPC's default roots when it is empty) and
  // must name the target's host, or tls_server_name when that is given.
  bool tls = false;
  std::string tls_ca_file;      // PEM CA certificates that signed the server's certificate
  std::string tls_cert_file;    // PEM client certificate chain, for mutual TLS
  std::string tls_key_file;     // its private key (with tls_cert_file)
  std::string tls_server_name;  // e.g. "localhost" when connecting to 127.0.0.1:50051
  // Bearer token sent with every call as "authorization: Bearer <token>": the token
  // itself (R3PM_TOKEN) or a file holding it; at most one of the two.
  std::string token;
  std::string token_file;

  bool UsesTls() const;
};

// The service config JSON for `settings` (exposed for tests).
std::string ServiceConfigJson(const ConnectionSettings& settings);

// A new channel with a short reconnect backoff: a command-line client (and a
// health poll on a server that is still starting) should not sit out gRPC's
// default backoff of up to two minutes. The token rides on the channel: with TLS
// as call credentials (gRPC sends them only over the verified connection),
// without TLS (a service mesh or loopback) as metadata added to every call.
// Throws std::invalid_argument naming the setting (and file) that is wrong:
// unreadable or non-PEM files, a certificate without its key, an empty token.
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionSettings& settings);

// Registers the connection flags on `app`: --server (R3PM_SERVER), --tls,
// --tls-ca, --tls-cert, --tls-key, --tls-server-name (R3PM_CLIENT_TLS_CA, _CERT,
// _KEY, _SERVER_NAME), --token-file (R3PM_TOKEN_FILE), --lb, --retries; and reads
// the token from R3PM_TOKEN (never a flag: `ps` would show it).
void AddConnectionFlags(CLI::App& app, ConnectionSettings& settings);

}  // namespace r3pm::client
