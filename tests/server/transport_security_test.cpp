// TLS and mutual TLS on the gRPC port, with certificates made by openssl at test
// time: a client that does not trust the server's CA, or (mTLS) that has no
// certificate from the client CA, gets no connection; the right one is served.
// The r3pm-server binary refuses to start on a bad security file and names it.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include "process.h"
#include "r3pm/common/error.h"
#include "security_fixtures.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

class TransportSecurity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server::ServerConfig tls = SecuredConfig();
    tls.tls_cert = Certificates().server_cert;
    tls.tls_key = Certificates().server_key;
    tls_server_ = StartSecuredServer(tls).release();
    server::ServerConfig mtls = tls;
    mtls.tls_client_ca = Certificates().ca;
    mtls_server_ = StartSecuredServer(mtls).release();
  }
  static void TearDownTestSuite() {
    delete tls_server_;
    delete mtls_server_;
  }
  // Mutual-TLS settings with the client certificate of the test CA.
  static client::ConnectionSettings WithClientCertificate() {
    client::ConnectionSettings settings = Connect(*mtls_server_, true);
    settings.tls_cert_file = Certificates().client_cert.string();
    settings.tls_key_file = Certificates().client_key.string();
    return settings;
  }
  static server::R3pmServer* tls_server_;
  static server::R3pmServer* mtls_server_;
};

server::R3pmServer* TransportSecurity::tls_server_ = nullptr;
server::R3pmServer* TransportSecurity::mtls_server_ = nullptr;

TEST_F(TransportSecurity, PlaintextClientGetsNoAnswerFromTlsServer) {
  const grpc::Status status = ListCadModels(Connect(*tls_server_, false));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(TransportSecurity, ClientTrustingAnotherCaRefusesTheServer) {
  client::ConnectionSettings settings = Connect(*tls_server_, true);
  settings.tls_ca_file = Certificates().other_ca.string();
  const grpc::Status status = ListCadModels(settings);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(TransportSecurity, ClientTrustingTheServersCaListsAndRegisters) {
  int models = 0;
  const grpc::Status list = ListCadModels(Connect(*tls_server_, true), &models);
  ASSERT_TRUE(list.ok()) << list.error_message();
  EXPECT_EQ(models, static_cast<int>(World().library.size()));
  double fitness = 0;
  const grpc::Status registration = RegisterSample(Connect(*tls_server_, true), &fitness);
  ASSERT_TRUE(registration.ok()) << registration.error_message();
  EXPECT_GT(fitness, 0);
  bool serving = false;
  EXPECT_TRUE(CheckHealth(Connect(*tls_server_, true), "", &serving).ok());
  EXPECT_TRUE(serving);
}

TEST_F(TransportSecurity, CertificateMustNameTheServer) {
  // The certificate names localhost and 127.0.0.1; an override replaces the
  // target's host in the check.
  client::ConnectionSettings settings = Connect(*tls_server_, true);
  settings.target = "localhost:" + std::to_string(tls_server_->port());
  EXPECT_TRUE(ListCadModels(settings).ok());
  settings.tls_server_name = "localhost";
  EXPECT_TRUE(ListCadModels(settings).ok());
  settings.tls_server_name = "registration.example.com";
  const grpc::Status status = ListCadModels(settings);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(TransportSecurity, MutualTlsRefusesClientWithoutCertificate) {
  const grpc::Status status = ListCadModels(Connect(*mtls_server_, true));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(TransportSecurity, MutualTlsRefusesCertificateOfAnotherCa) {
  client::ConnectionSettings settings = WithClientCertificate();
  settings.tls_cert_file = Certificates().other_client_cert.string();
  settings.tls_key_file = Certificates().other_client_key.string();
  const grpc::Status status = ListCadModels(settings);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(TransportSecurity, MutualTlsServesClientWithCertificate) {
  int models = 0;
  const grpc::Status list = ListCadModels(WithClientCertificate(), &models);
  ASSERT_TRUE(list.ok()) << list.error_message();
  EXPECT_EQ(models, static_cast<int>(World().library.size()));
  double fitness = 0;
  const grpc::Status registration = RegisterSample(WithClientCertificate(), &fitness);
  ASSERT_TRUE(registration.ok()) << registration.error_message();
  EXPECT_GT(fitness, 0);
}

// --- start-up checks of the files, in-process (the message) and in the binary (the exit)

// Start()'s error for `config`, "" when it started.
std::string StartError(const server::ServerConfig& config) {
  try {
    server::R3pmServer server(config);
    server.Start();
    server.Shutdown(0);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

std::filesystem::path WriteFile(const std::string& name, const std::string& text) {
  const auto path = World().dir / name;
  std::ofstream(path) << text;
  return path;
}

TEST(TransportSecurityFiles, EveryBadFileIsNamedAtStart) {
  server::ServerConfig config = SecuredConfig();
  config.tls_cert = Certificates().server_cert;
  config.tls_key = Certificates().server_key;
  ASSERT_EQ(StartError(config), "");

  server::ServerConfig c = config;
  c.tls_cert = World().dir / "no-such-cert.pem";
  EXPECT_THAT(StartError(c), HasSubstr("cannot read the TLS certificate (--tls-cert) '" +
                                       c.tls_cert.string() + "': no such file"));
  c = config;
  c.tls_cert = WriteFile("garbage-cert.pem", "this is not a certificate\n");
  EXPECT_THAT(StartError(c), HasSubstr("'" + c.tls_cert.string() + "' holds no PEM certificate"));
  c = config;
  c.tls_key = WriteFile("garbage-key.pem", "-----BEGIN PRIVATE KEY-----\nnope\n");
  EXPECT_THAT(StartError(c), HasSubstr("'" + c.tls_key.string() + "' holds no unencrypted PEM"));
  c = config;
  c.tls_key = Certificates().client_key;  // a real key, of another certificate
  EXPECT_THAT(StartError(c),
              HasSubstr("the private key '" + c.tls_key.string() +
                        "' does not belong to the certificate '" + c.tls_cert.string() + "'"));
  c = config;
  {  // a certificate cut off in the middle of its base64
    std::ifstream in(Certificates().server_cert);
    const std::string pem{std::istreambuf_iterator<char>(in), {}};
    c.tls_cert = WriteFile("truncated-cert.pem", pem.substr(0, pem.size() / 2));
  }
  EXPECT_THAT(StartError(c), HasSubstr("'" + c.tls_cert.string() + "' has a corrupt PEM"));
  c = config;
  c.tls_cert = Certificates().expired_server_cert;
  c.tls_key = Certificates().expired_server_key;
  EXPECT_THAT(StartError(c), HasSubstr("'" + c.tls_cert.string() + "' has expired"));
  c = config;
  c.tls_cert = World().dir.path();  // a directory
  EXPECT_THAT(StartError(c), HasSubstr("not a regular file"));
  c = config;
  c.tls_client_ca = WriteFile("empty-ca.pem", "");
  EXPECT_THAT(StartError(c), HasSubstr("TLS client CA (--tls-client-ca) '" +
                                       c.tls_client_ca.string() + "' is empty"));
  c = config;
  c.tls_client_ca = WriteFile("garbage-ca.pem", "garbage");
  EXPECT_THAT(StartError(c), HasSubstr("'" + c.tls_client_ca.string() + "' holds no PEM"));
  c = config;
  c.tls_key.clear();
  EXPECT_THAT(StartError(c), HasSubstr("--tls-cert and --tls-key go together"));
}

// The server binary with `arguments` (after the test model and CAD library) and
// `env`; its exit code (nullopt: still running after 20 s) and its output.
std::pair<std::optional<int>, std::string> RunServerBinary(
    const std::vector<std::string>& arguments, const std::vector<std::string>& env,
    const std::string& log_name) {
  std::vector<std::string> argv = {
      R3PM_SERVER_BINARY,          "--address", "127.0.0.1:0",
      "--metrics-address",         "off",       "--model",
      World().model_path.string(), "--cad-dir", World().cad_dir.string()};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  const auto log = World().dir / log_name;
  ChildProcess server(argv, log, env);
  const std::optional<int> exit_code = server.Wait(std::chrono::seconds(20));
  std::ifstream in(log);
  return {exit_code, std::string{std::istreambuf_iterator<char>(in), {}}};
}

TEST(TransportSecurityFiles, ServerBinaryExitsNamingTheBadFile) {
  const auto garbage = WriteFile("binary-garbage.pem", "garbage\n");
  const std::string key = Certificates().server_key.string();
  {  // by flag
    const auto [code, out] =
        RunServerBinary({"--tls-cert", garbage.string(), "--tls-key", key}, {}, "bad-flag.log");
    ASSERT_TRUE(code.has_value()) << "the server did not exit: " << out;
    EXPECT_NE(*code, 0);
    EXPECT_THAT(out, HasSubstr("cannot start"));
    EXPECT_THAT(out, HasSubstr(garbage.string()));
  }
  {  // by the R3PM_* variables; a key others may read is worth a warning
    const auto readable_key = World().dir / "readable.key";
    std::filesystem::copy_file(key, readable_key,
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::permissions(readable_key, std::filesystem::perms::owner_read |
                                                   std::filesystem::perms::group_read |
                                                   std::filesystem::perms::others_read);
    const auto [code, out] = RunServerBinary(
        {},
        {"R3PM_TLS_CERT=" + Certificates().server_cert.string(),
         "R3PM_TLS_KEY=" + readable_key.string(), "R3PM_TLS_CLIENT_CA=" + garbage.string()},
        "bad-env.log");
    ASSERT_TRUE(code.has_value()) << "the server did not exit: " << out;
    EXPECT_NE(*code, 0);
    EXPECT_THAT(out, HasSubstr("TLS client CA (--tls-client-ca) '" + garbage.string() + "'"));
    EXPECT_THAT(out, HasSubstr("'" + readable_key.string() + "' is readable by other users"));
  }
  {  // the token from R3PM_AUTH_TOKEN is checked too, and may not come twice
    const auto [code, out] = RunServerBinary({}, {"R3PM_AUTH_TOKEN=short"}, "short-token.log");
    ASSERT_TRUE(code.has_value()) << "the server did not exit: " << out;
    EXPECT_NE(*code, 0);
    EXPECT_THAT(out, HasSubstr("R3PM_AUTH_TOKEN has 5 characters"));
    const auto [twice_code, twice_out] =
        RunServerBinary({"--auth-token-file", garbage.string()},
                        {"R3PM_AUTH_TOKEN=0123456789abcdef0123"}, "token-twice.log");
    ASSERT_TRUE(twice_code.has_value()) << "the server did not exit: " << twice_out;
    EXPECT_EQ(*twice_code, 2);
    EXPECT_THAT(twice_out, HasSubstr("the bearer token is given twice"));
  }
  {  // a half-given pair is a command-line error
    const auto [code, out] = RunServerBinary({"--tls-key", key}, {}, "half-pair.log");
    ASSERT_TRUE(code.has_value()) << "the server did not exit: " << out;
    EXPECT_EQ(*code, 2);
    EXPECT_THAT(out, HasSubstr("--tls-cert and --tls-key go together"));
  }
}

}  // namespace
}  // namespace r3pm::testing
