#pragma once
// What the TLS and token tests share: certificates made with the openssl command
// at test time (never committed, so they cannot expire in the repository), and
// in-process servers with security settings that serve the shared test assets.

#include <grpcpp/support/status.h>

#include <filesystem>
#include <memory>
#include <string>

#include "client/channel.h"
#include "server/server.h"
#include "support/temp_dir.h"

namespace r3pm::testing {

// One test CA with a server certificate (SAN DNS:localhost, IP:127.0.0.1) and a
// client certificate, and a second, unrelated CA with a client certificate of its
// own; and a server certificate that has expired. EC P-256 keys: quick to make.
// Valid for two days from now.
struct TestCertificates {
  TempDir dir;
  std::filesystem::path ca, server_cert, server_key, client_cert, client_key;
  std::filesystem::path other_ca, other_client_cert, other_client_key;
  std::filesystem::path expired_server_cert, expired_server_key;  // expired yesterday
};

// Made on first use; fails the test (ADD_FAILURE) naming the openssl command that failed.
const TestCertificates& Certificates();

// A bearer token a server in these tests requires (32 hex digits).
inline constexpr const char* kTestToken = "0123456789abcdef0123456789abcdef";

// TestConfig() with metrics off (no Prometheus exposer to tear down per server).
server::ServerConfig SecuredConfig();
// An in-process server of `config` (SecuredConfig() with TLS or token fields set),
// started and serving the shared assets, which are loaded once for all of them.
std::unique_ptr<server::R3pmServer> StartSecuredServer(const server::ServerConfig& config);

std::string LoopbackAddress(const server::R3pmServer& server);

// Client settings for `server`: TLS with the test CA when `tls`.
client::ConnectionSettings Connect(const server::R3pmServer& server, bool tls);

// Calls through client::MakeChannel(settings), each with a 5 s deadline.
// ListCadModels; *count gets the number of models.
grpc::Status ListCadModels(const client::ConnectionSettings& settings, int* count = nullptr);
// Registers the bundled sample scan (a few iterations); *fitness gets the result's.
grpc::Status RegisterSample(const client::ConnectionSettings& settings, double* fitness = nullptr);
// The health service; *serving is true for SERVING.
grpc::Status CheckHealth(const client::ConnectionSettings& settings, const std::string& service,
                         bool* serving);

}  // namespace r3pm::testing
