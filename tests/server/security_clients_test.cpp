// The command-line clients against the r3pm-server binary with mutual TLS and a
// bearer token, all set by flags and variables; the clients' connection flags and
// their errors; metrics on loopback unless the operator says otherwise.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>

#include "process.h"
#include "security_fixtures.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

std::filesystem::path WriteToken(const std::string& name, const std::string& token) {
  const auto path = World().dir / name;
  std::ofstream(path) << token << "\n";
  std::filesystem::permissions(
      path, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  return path;
}

std::vector<std::string> Join(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(SecureClients, CommandLineClientsUseMutualTlsAndTokenWithTheServerBinary) {
  const TestCertificates& certs = Certificates();
  const std::string token_file = WriteToken("binary-token", kTestToken).string();
  const std::string address = "127.0.0.1:" + std::to_string(FreePort());
  ChildProcess server(
      {R3PM_SERVER_BINARY, "--address", address, "--metrics-address", "off", "--model",
       World().model_path.string(), "--cad-dir", World().cad_dir.string(), "--workers", "2",
       "--tls-cert", certs.server_cert.string(), "--tls-key", certs.server_key.string(),
       "--tls-client-ca", certs.ca.string(), "--auth-token-file", token_file},
      World().dir / "secure-server.log");
  const std::vector<std::string> mtls = {"--server",   address,
                                         "--tls-ca",   certs.ca.string(),
                                         "--tls-cert", certs.client_cert.string(),
                                         "--tls-key",  certs.client_key.string()};

  // Health needs the certificate (it is the transport) but no token.
  const ProcessResult health =
      RunProcess(Join(Join({R3PM_CLIENT_BINARY}, mtls), {"health", "--wait", "60"}));
  ASSERT_EQ(health.exit_code, 0) << health.err;
  EXPECT_THAT(health.out, HasSubstr("SERVING"));

  const ProcessResult no_token = RunProcess(Join(Join({R3PM_CLIENT_BINARY}, mtls), {"list"}));
  EXPECT_EQ(no_token.exit_code, 1);
  EXPECT_THAT(no_token.err, HasSubstr("UNAUTHENTICATED"));

  const ProcessResult registered = RunProcess(
      Join(Join({R3PM_CLIENT_BINARY}, mtls),
           {"--token-file", token_file, "--json", "register", "--cad", World().cad_id,
            "--iterations", "3", "--request-id", "over-mtls", World().scan_path.string()}));
  ASSERT_EQ(registered.exit_code, 0) << registered.err;
  const auto result = nlohmann::json::parse(registered.out);
  EXPECT_EQ(result["request_id"], "over-mtls");
  EXPECT_GT(result["fitness"].get<double>(), 0);

  // The server and the token from the environment; the certificate checked against
  // the name "localhost" rather than the address.
  const ProcessResult from_env = RunProcess(
      {R3PM_CLIENT_BINARY, "--tls-ca", certs.ca.string(), "--tls-cert", certs.client_cert.string(),
       "--tls-key", certs.client_key.string(), "--tls-server-name", "localhost", "list"},
      {"R3PM_SERVER=" + address, std::string("R3PM_TOKEN=") + kTestToken});
  EXPECT_EQ(from_env.exit_code, 0) << from_env.err;
  EXPECT_THAT(from_env.out, HasSubstr(World().cad_id));

  const ProcessResult no_certificate =
      RunProcess({R3PM_CLIENT_BINARY, "--server", address, "--tls-ca", certs.ca.string(),
                  "--token-file", token_file, "--timeout", "5", "list"});
  EXPECT_EQ(no_certificate.exit_code, 1);
  EXPECT_THAT(no_certificate.err, HasSubstr("UNAVAILABLE"));

  if (!std::string(R3PM_PYTHON).empty()) {
    const std::vector<std::string> python = {
        R3PM_PYTHON,  R3PM_SOURCE_DIR "/client/python/r3pm_client.py",
        "--server",   address,
        "--tls-ca",   certs.ca.string(),
        "--tls-cert", certs.client_cert.string(),
        "--tls-key",  certs.client_key.string()};
    const std::vector<std::string> env = {"PYTHONPATH=" R3PM_PYTHON_PATH};
    const ProcessResult py = RunProcess(Join(python, {"--token-file", token_file, "list"}), env);
    EXPECT_EQ(py.exit_code, 0) << py.err;
    EXPECT_THAT(py.out, HasSubstr(World().cad_id));
    const ProcessResult py_no_token = RunProcess(Join(python, {"list"}), env);
    EXPECT_EQ(py_no_token.exit_code, 1);
    EXPECT_THAT(py_no_token.err, HasSubstr("UNAUTHENTICATED"));
  }

  server.Signal(SIGTERM);
  const std::optional<int> exit_code = server.Wait(std::chrono::seconds(20));
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, 0);
}

TEST(SecureClients, CommandLineClientNamesABadTlsOrTokenSetting) {
  const std::string missing = (World().dir / "missing.pem").string();
  const auto run = [](const std::vector<std::string>& args,
                      const std::vector<std::string>& env = {}) {
    return RunProcess(Join(Join({R3PM_CLIENT_BINARY, "--server", "127.0.0.1:1"}, args), {"list"}),
                      env);
  };
  ProcessResult r = run({"--tls-ca", missing});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cannot read the CA file (--tls-ca) '" + missing + "'"));
  const auto not_pem = WriteToken("not-a-pem", "plain words");
  r = run({"--tls-ca", not_pem.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("'" + not_pem.string() + "' is not a PEM file"));
  r = run({"--tls-cert", Certificates().client_cert.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--tls-cert and --tls-key go together"));
  r = run({"--token-file", missing});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cannot read the token file (--token-file) '" + missing + "'"));
  r = run({"--token-file", WriteToken("client-token", kTestToken).string()},
          {std::string("R3PM_TOKEN=") + kTestToken});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("given twice"));
  r = run({"--lb", "random"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--lb"));
}

TEST(ConnectionFlags, EveryFlagLandsInTheSettings) {
  CLI::App app;
  client::ConnectionSettings settings;
  client::AddConnectionFlags(app, settings);
  app.parse(
      "--server ipv4:127.0.0.1:1,127.0.0.1:2 --tls-ca ca.pem --tls-cert c.pem --tls-key k.pem "
      "--tls-server-name r3pm.internal --token-file token --lb round_robin --retries 2",
      false);
  EXPECT_EQ(settings.target, "ipv4:127.0.0.1:1,127.0.0.1:2");
  EXPECT_EQ(settings.tls_ca_file, "ca.pem");
  EXPECT_EQ(settings.tls_cert_file, "c.pem");
  EXPECT_EQ(settings.tls_key_file, "k.pem");
  EXPECT_EQ(settings.tls_server_name, "r3pm.internal");
  EXPECT_EQ(settings.token_file, "token");
  EXPECT_EQ(settings.load_balancing, "round_robin");
  EXPECT_EQ(settings.max_attempts, 3);
  EXPECT_TRUE(settings.UsesTls());

  CLI::App defaults;
  client::ConnectionSettings plain;
  client::AddConnectionFlags(defaults, plain);
  defaults.parse("", false);
  EXPECT_FALSE(plain.UsesTls());
  EXPECT_EQ(plain.max_attempts, 1);
  EXPECT_EQ(plain.load_balancing, "pick_first");

  CLI::App bad;
  client::ConnectionSettings ignored;
  client::AddConnectionFlags(bad, ignored);
  EXPECT_THROW(bad.parse("--retries 5", false), CLI::ValidationError);
}

TEST(ConnectionFlags, MakeChannelNamesTheBadSetting) {
  const auto error_for = [](const client::ConnectionSettings& settings) -> std::string {
    try {
      client::MakeChannel(settings);
      return "";
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
  };
  client::ConnectionSettings settings;
  settings.tls_key_file = Certificates().client_key.string();
  EXPECT_THAT(error_for(settings), HasSubstr("only the key was given"));
  settings = {};
  settings.token = "  \n";
  EXPECT_THAT(error_for(settings), HasSubstr("R3PM_TOKEN is empty"));
  settings.token = "two words";
  EXPECT_THAT(error_for(settings), HasSubstr("not printable ASCII"));
  settings = {};
  settings.tls_ca_file = Certificates().ca.string();
  settings.tls_cert_file = Certificates().client_cert.string();
  settings.tls_key_file = Certificates().client_key.string();
  settings.token = kTestToken;
  EXPECT_EQ(error_for(settings), "");
}

TEST(MetricsExposure, MetricsListenOnLoopbackUnlessConfigured) {
  EXPECT_EQ(server::ServerConfig().metrics_address, "127.0.0.1:9464");
  const ProcessResult help = RunProcess({R3PM_SERVER_BINARY, "--help"});
  EXPECT_THAT(help.out, HasSubstr("127.0.0.1:9464"));
  // The container image is what exposes them, explicitly.
  std::ifstream dockerfile(R3PM_SOURCE_DIR "/Dockerfile");
  const std::string text{std::istreambuf_iterator<char>(dockerfile), {}};
  EXPECT_THAT(text, HasSubstr("R3PM_METRICS_ADDRESS=0.0.0.0:9464"));
}

}  // namespace
}  // namespace r3pm::testing
