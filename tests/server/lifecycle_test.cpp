// Health goes NOT_SERVING -> SERVING as the assets load; the r3pm-server binary
// drains in-flight requests on SIGTERM and exits 0.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <future>
#include <thread>

#include "client/scan_upload.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "process.h"
#include "server/serving_assets.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using grpc::health::v1::HealthCheckResponse;

// The health status, or UNKNOWN when the call itself fails.
HealthCheckResponse::ServingStatus Health(const std::string& address,
                                          const std::string& service = "") {
  auto stub = grpc::health::v1::Health::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  HealthCheckResponse response;
  if (!stub->Check(&context, request, &response).ok()) return HealthCheckResponse::UNKNOWN;
  return response.status();
}

TEST(Lifecycle, HealthIsNotServingUntilModelAndLibraryAreLoaded) {
  server::ServerConfig config = TestConfig();
  config.metrics_address = "off";
  server::R3pmServer server(config);
  server.Start();
  const std::string address = "127.0.0.1:" + std::to_string(server.port());
  EXPECT_EQ(Health(address), HealthCheckResponse::NOT_SERVING);
  EXPECT_EQ(Health(address, "r3pm.v1.Registration"), HealthCheckResponse::NOT_SERVING);
  {
    auto stub = NewStub(address);
    grpc::ClientContext context;
    v1::RegistrationResult result;
    const grpc::Status status =
        client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
    EXPECT_THAT(status.error_message(), ::testing::HasSubstr("loading"));
  }
  server.SetAssets(server::LoadServingAssets(config));
  EXPECT_EQ(Health(address), HealthCheckResponse::SERVING);
  EXPECT_EQ(Health(address, "r3pm.v1.Registration"), HealthCheckResponse::SERVING);
  server.Shutdown(1.0);
}

TEST(Lifecycle, ServerBinaryPrintsHelpWithEveryFlagAndItsVariable) {
  const ProcessResult help = RunProcess({R3PM_SERVER_BINARY, "--help"});
  EXPECT_EQ(help.exit_code, 0);
  for (const char* flag :
       {"--address", "--metrics-address", "--model", "--cad-dir", "--workers", "--max-inflight",
        "--log-format", "--tls-cert", "--tls-key", "--tls-client-ca", "--auth-token-file",
        "R3PM_ADDRESS", "R3PM_MAX_INFLIGHT", "R3PM_TLS_CERT", "R3PM_TLS_KEY", "R3PM_TLS_CLIENT_CA",
        "R3PM_AUTH_TOKEN_FILE", "R3PM_AUTH_TOKEN"}) {
    EXPECT_THAT(help.out, ::testing::HasSubstr(flag));
  }
  const ProcessResult bad = RunProcess({R3PM_SERVER_BINARY, "--log-format", "xml"});
  EXPECT_NE(bad.exit_code, 0);
}

TEST(Lifecycle, SigtermLetsInFlightRequestsFinishAndExitsZero) {
  const int port = FreePort(), metrics_port = FreePort();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  ChildProcess server(
      {R3PM_SERVER_BINARY, "--address", address, "--metrics-address",
       "127.0.0.1:" + std::to_string(metrics_port), "--model", World().model_path.string(),
       "--cad-dir", World().cad_dir.string(), "--workers", "2", "--log-format", "json",
       // A grace no build runs out of (a sanitized one takes seconds per request):
       // the test is that in-flight requests finish, not how fast.
       "--shutdown-grace", "120"},
      World().dir / "sigterm-server.log");
  bool serving = false;
  for (int i = 0; i < 600 && !serving; ++i) {
    serving = Health(address) == HealthCheckResponse::SERVING;
    if (!serving) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(serving) << "the server never became SERVING";

  // Three requests of a few hundred milliseconds each: with two workers, one waits.
  constexpr int kRequests = 3;
  std::vector<std::future<grpc::Status>> requests;
  for (int i = 0; i < kRequests; ++i) {
    requests.push_back(std::async(std::launch::async, [&address, i] {
      auto stub = NewStub(address);
      grpc::ClientContext context;
      v1::ScanHeader header = Header(World().cad_id, "drain-" + std::to_string(i));
      header.mutable_options()->set_iterations(12);
      header.mutable_options()->set_points(1024);
      // In flight at the signal, and done within the grace on a sanitized build too.
      header.mutable_options()->mutable_hypotheses()->set_budget_ms(200);
      v1::RegistrationResult result;
      return client::RegisterScan(*stub, context, header, World().scan.points, &result);
    }));
  }
  double inflight = 0;
  for (int i = 0; i < 400 && inflight < kRequests; ++i) {
    inflight = MetricsScrape(HttpGet(metrics_port, "/metrics")).Value("r3pm_inflight_requests");
    if (inflight < kRequests) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(inflight, kRequests);
  server.Signal(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  {
    // Draining (or already gone): new calls are refused.
    auto stub = NewStub(address);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::RegistrationResult result;
    const grpc::Status late =
        client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result);
    EXPECT_EQ(late.error_code(), grpc::StatusCode::UNAVAILABLE) << late.error_message();
  }
  for (auto& request : requests) {
    const grpc::Status status = request.get();
    EXPECT_TRUE(status.ok()) << status.error_message();
  }
  const std::optional<int> exit_code = server.Wait(std::chrono::seconds(150));
  ASSERT_TRUE(exit_code.has_value()) << "the server did not exit after SIGTERM";
  EXPECT_EQ(*exit_code, 0);
  // One JSON line per request, with its id and status.
  std::ifstream log(World().dir / "sigterm-server.log");
  const std::string text{std::istreambuf_iterator<char>(log), {}};
  for (int i = 0; i < kRequests; ++i) {
    EXPECT_THAT(text, ::testing::HasSubstr("\"request_id\":\"drain-" + std::to_string(i) + "\""));
  }
  EXPECT_THAT(text, ::testing::HasSubstr("\"status\":\"OK\""));
}

}  // namespace
}  // namespace r3pm::testing
