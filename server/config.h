#pragma once
// The server's configuration: one field per command-line flag, each flag with an
// R3PM_* environment-variable override, every default usable out of the box.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "r3pm/common/units.h"
#include "r3pm/hypotheses/settings.h"

namespace r3pm::server {

enum class LogFormat { kText, kJson };

struct ServerConfig {
  std::string address = "0.0.0.0:50051";  // gRPC listening address
  // Prometheus /metrics; "off" disables. Loopback by default: the metrics reveal
  // CAD ids and traffic, so exposing them is the operator's choice (the container
  // image sets 0.0.0.0:9464).
  std::string metrics_address = "127.0.0.1:9464";
  std::filesystem::path model;         // weights file
  bool model_given = false;            // false: the shipped default, fallback allowed
  std::filesystem::path cad_dir;       // CAD library directory
  std::optional<LengthUnit> cad_unit;  // unit of CAD files without a units.txt
  int workers = 0;                     // pipeline threads; 0 = one per core
  int threads_per_request = 1;         // thread budget of one registration
  // Probing time of a registration that does not set its own (HypothesisSettings).
  double hypothesis_budget_ms = HypothesisSettings{}.budget_ms;
  int max_inflight = 0;                  // 0 = 4 x workers
  uint64_t max_scan_points = 5'000'000;  // per scan
  int max_message_bytes = 8 << 20;       // per gRPC message (64k points are 768 KiB)
  // An upload that pauses longer, or a scan still arriving after the limit, is
  // ended (DEADLINE_EXCEEDED): a stalled client cannot hold memory or a call open.
  std::chrono::milliseconds upload_idle_timeout{5000};
  std::chrono::milliseconds upload_time_limit{30000};
  int max_uploads_per_peer = 64;        // calls one client address may have open
  double shutdown_grace_s = 10.0;       // drain time for in-flight requests
  int keepalive_time_s = 30;            // server pings an idle connection this often
  int keepalive_timeout_s = 10;         // and drops it if the ping is not answered
  int min_client_ping_interval_s = 10;  // clients may ping no more often than this
  // Transport security (see deploy/SECURITY.md). Empty paths: plaintext.
  std::filesystem::path tls_cert;       // PEM certificate chain of the server; with tls_key: TLS
  std::filesystem::path tls_key;        // PEM private key of tls_cert
  std::filesystem::path tls_client_ca;  // PEM CAs; given: clients must present a certificate
                                        // signed by one of them (mutual TLS)
  // Bearer token every r3pm.v1 call must carry ("authorization: Bearer <token>");
  // empty: no token check. From --auth-token-file or R3PM_AUTH_TOKEN (never a flag
  // value, which `ps` would show).
  std::filesystem::path auth_token_file;
  std::string auth_token;
  LogFormat log_format = LogFormat::kText;
  std::string log_level = "info";

  // Fills the zero defaults (workers, max_inflight) from the machine.
  void Resolve();
  // Throws r3pm::Error for a half-given TLS setup (key without certificate, client
  // CA without either) or a token given both by file and by variable. The files
  // themselves are read (and checked) when the server starts.
  void CheckSecurity() const;
};

// Parses flags (and R3PM_* environment variables; a flag wins over its variable).
// Returns nullopt when the process should exit with *exit_code: after --help or
// --version (0) or a flag error, which has been printed (non-zero). Throws
// r3pm::Error for a bad unit name or an inconsistent TLS/token configuration.
std::optional<ServerConfig> ParseServerConfig(int argc, char** argv, int* exit_code);

}  // namespace r3pm::server
