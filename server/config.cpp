#include "server/config.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <thread>

#include "r3pm/common/error.h"
#include "r3pm/io/bundled_data.h"

namespace r3pm::server {

void ServerConfig::Resolve() {
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Four requests per worker keep the workers busy while others are still uploading,
  // yet bound the memory held by scans that wait.
  if (max_inflight <= 0) max_inflight = 4 * workers;
}

void ServerConfig::CheckSecurity() const {
  if (tls_cert.empty() != tls_key.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                "--tls-cert and --tls-key go together (R3PM_TLS_CERT, R3PM_TLS_KEY); only " +
                    std::string(tls_cert.empty() ? "the key" : "the certificate") + " was given");
  }
  if (!tls_client_ca.empty() && tls_cert.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                "--tls-client-ca (mutual TLS) needs --tls-cert and --tls-key as well");
  }
  if (!auth_token_file.empty() && !auth_token.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                "the bearer token is given twice, by --auth-token-file (R3PM_AUTH_TOKEN_FILE) "
                "and by R3PM_AUTH_TOKEN; give one");
  }
}

std::optional<ServerConfig> ParseServerConfig(int argc, char** argv, int* exit_code) {
  ServerConfig config;
  config.model = DefaultModelPath();
  config.cad_dir = DefaultCadDir();
  std::string cad_unit, log_format = "text", model;

  CLI::App app{"r3pm-server: registers 3D scans of parts to their CAD models over gRPC"};
  app.set_version_flag("--version", R3PM_VERSION);
  app.option_defaults()->always_capture_default();
  app.add_option("--address", config.address, "gRPC listening address host:port")
      ->envname("R3PM_ADDRESS");
  app.add_option("--metrics-address", config.metrics_address,
                 "Prometheus /metrics address host:port, or 'off'")
      ->envname("R3PM_METRICS_ADDRESS");
  app.add_option("--model", model,
                 "Weights file (.r3w); default " + config.model.string() +
                     " (an untrained seeded network when that file is absent)")
      ->envname("R3PM_MODEL");
  app.add_option("--cad-dir", config.cad_dir, "Directory of CAD models (.stl .obj .off .ply)")
      ->envname("R3PM_CAD_DIR");
  app.add_option("--cad-unit", cad_unit,
                 "Unit of the CAD files (mm, cm, m, inch) where the directory has no units.txt; "
                 "default mm")
      ->envname("R3PM_CAD_UNIT");
  app.add_option("--workers", config.workers, "Pipeline worker threads; 0 = one per core")
      ->envname("R3PM_WORKERS")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--threads-per-request", config.threads_per_request,
                 "Threads one registration may use")
      ->envname("R3PM_THREADS_PER_REQUEST")
      ->check(CLI::Range(1, 256));
  app.add_option(
         "--hypothesis-budget-ms", config.hypothesis_budget_ms,
         "Time a registration probes pose hypotheses, unless the request sets its own (a slower "
         "machine needs more for the same accuracy; the call's deadline caps it)")
      ->envname("R3PM_HYPOTHESIS_BUDGET_MS")
      ->check(CLI::Range(0.0, 60000.0))
      ->capture_default_str();
  app.add_option("--max-inflight", config.max_inflight,
                 "Complete scans queued or running beyond which new ones get "
                 "RESOURCE_EXHAUSTED; 0 = 4 x workers")
      ->envname("R3PM_MAX_INFLIGHT")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-scan-points", config.max_scan_points, "Most points one scan may have")
      ->envname("R3PM_MAX_SCAN_POINTS")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-message-bytes", config.max_message_bytes,
                 "Largest gRPC message accepted, in bytes")
      ->envname("R3PM_MAX_MESSAGE_BYTES")
      ->check(CLI::Range(1024, 1 << 30));
  double idle_s = 5.0, limit_s = 30.0;
  app.add_option("--upload-idle-timeout", idle_s,
                 "Seconds a scan's upload may pause between messages before it is ended "
                 "(DEADLINE_EXCEEDED)")
      ->envname("R3PM_UPLOAD_IDLE_TIMEOUT")
      ->check(CLI::Range(0.05, 3600.0));
  app.add_option("--upload-time-limit", limit_s,
                 "Seconds one scan's upload may take in all before it is ended (DEADLINE_EXCEEDED)")
      ->envname("R3PM_UPLOAD_TIME_LIMIT")
      ->check(CLI::Range(0.05, 86400.0));
  app.add_option("--max-uploads-per-peer", config.max_uploads_per_peer,
                 "Calls one client address may have open at once (Register or RegisterStream)")
      ->envname("R3PM_MAX_UPLOADS_PER_PEER")
      ->check(CLI::Range(1, 100000));
  app.add_option("--shutdown-grace", config.shutdown_grace_s,
                 "Seconds in-flight requests may take to finish after SIGTERM/SIGINT")
      ->envname("R3PM_SHUTDOWN_GRACE")
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--keepalive-time", config.keepalive_time_s,
                 "Seconds between keepalive pings on an idle connection")
      ->envname("R3PM_KEEPALIVE_TIME")
      ->check(CLI::Range(1, 86400));
  app.add_option("--keepalive-timeout", config.keepalive_timeout_s,
                 "Seconds to wait for a keepalive ping's answer before closing the connection")
      ->envname("R3PM_KEEPALIVE_TIMEOUT")
      ->check(CLI::Range(1, 3600));
  app.add_option("--min-client-ping-interval", config.min_client_ping_interval_s,
                 "Shortest interval between client keepalive pings the server tolerates, s")
      ->envname("R3PM_MIN_CLIENT_PING_INTERVAL")
      ->check(CLI::Range(1, 3600));
  app.add_option("--tls-cert", config.tls_cert,
                 "PEM certificate chain of the server; with --tls-key the gRPC port speaks TLS")
      ->envname("R3PM_TLS_CERT");
  app.add_option("--tls-key", config.tls_key, "PEM private key of --tls-cert")
      ->envname("R3PM_TLS_KEY");
  app.add_option("--tls-client-ca", config.tls_client_ca,
                 "PEM CA certificates; given, every client must present a certificate signed "
                 "by one of them (mutual TLS)")
      ->envname("R3PM_TLS_CLIENT_CA");
  app.add_option("--auth-token-file", config.auth_token_file,
                 "File holding the bearer token every r3pm.v1 call must send as 'authorization: "
                 "Bearer <token>' (health stays open); or set R3PM_AUTH_TOKEN to the token")
      ->envname("R3PM_AUTH_TOKEN_FILE");
  app.add_option("--log-format", log_format, "Log lines as plain text or one JSON object each")
      ->envname("R3PM_LOG_FORMAT")
      ->check(CLI::IsMember({"text", "json"}));
  app.add_option("--log-level", config.log_level, "trace, debug, info, warn, error")
      ->envname("R3PM_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    *exit_code = app.exit(e);
    return std::nullopt;
  }
  if (!model.empty()) {
    config.model = model;
    config.model_given = true;
  }
  if (!cad_unit.empty()) config.cad_unit = LengthUnitFromString(cad_unit);
  config.upload_idle_timeout = std::chrono::milliseconds(static_cast<int64_t>(idle_s * 1e3));
  config.upload_time_limit = std::chrono::milliseconds(static_cast<int64_t>(limit_s * 1e3));
  if (const char* token = std::getenv("R3PM_AUTH_TOKEN")) config.auth_token = token;
  config.CheckSecurity();
  config.log_format = log_format == "json" ? LogFormat::kJson : LogFormat::kText;
  config.Resolve();
  *exit_code = 0;
  return config;
}

}  // namespace r3pm::server
