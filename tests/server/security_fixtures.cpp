#include "security_fixtures.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "client/scan_upload.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "process.h"
#include "server/serving_assets.h"
#include "test_world.h"

namespace r3pm::testing {

namespace {

// RunProcess does not search PATH.
std::string OpensslBinary() {
  std::istringstream path(std::getenv("PATH") ? std::getenv("PATH") : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(path, dir, ':')) {
    const auto candidate = std::filesystem::path(dir) / "openssl";
    if (std::filesystem::exists(candidate)) return candidate.string();
  }
  return "/usr/bin/openssl";
}

// Extensions by section; no system openssl.cnf is read, so the certificates are
// the same on every machine.
constexpr const char* kOpensslConfig = R"(
[req]
distinguished_name = dn
prompt = no
[dn]
CN = unused
[ca_ext]
basicConstraints = critical,CA:TRUE
keyUsage = critical,keyCertSign,cRLSign
subjectKeyIdentifier = hash
[server_ext]
basicConstraints = CA:FALSE
keyUsage = critical,digitalSignature,keyEncipherment
extendedKeyUsage = serverAuth
subjectAltName = DNS:localhost,IP:127.0.0.1
[client_ext]
basicConstraints = CA:FALSE
keyUsage = critical,digitalSignature,keyEncipherment
extendedKeyUsage = clientAuth
)";

void Openssl(const std::vector<std::string>& arguments) {
  std::vector<std::string> argv = {OpensslBinary()};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  const ProcessResult run = RunProcess(argv);
  if (run.exit_code != 0) {
    std::string command;
    for (const auto& a : argv) command += a + " ";
    ADD_FAILURE() << "openssl failed (" << run.exit_code << "): " << command << "\n" << run.err;
  }
}

void MakeCa(const std::filesystem::path& dir, const std::string& name,
            const std::filesystem::path& cnf) {
  Openssl({"req", "-config", cnf.string(), "-x509", "-newkey", "ec", "-pkeyopt",
           "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", (dir / (name + ".key")).string(),
           "-out", (dir / (name + ".pem")).string(), "-days", "2", "-subj", "/CN=" + name,
           "-extensions", "ca_ext"});
}

// `days` -1 makes a certificate that expired a day ago.
void MakeLeaf(const std::filesystem::path& dir, const std::string& name, const std::string& ca,
              const std::string& extensions, int serial, const std::filesystem::path& cnf,
              int days = 2) {
  const auto csr = dir / (name + ".csr");
  Openssl({"req", "-config", cnf.string(), "-new", "-newkey", "ec", "-pkeyopt",
           "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", (dir / (name + ".key")).string(),
           "-out", csr.string(), "-subj", "/CN=" + name});
  Openssl({"x509", "-req", "-in", csr.string(), "-CA", (dir / (ca + ".pem")).string(), "-CAkey",
           (dir / (ca + ".key")).string(), "-set_serial", std::to_string(serial), "-days",
           std::to_string(days), "-extfile", cnf.string(), "-extensions", extensions, "-out",
           (dir / (name + ".pem")).string()});
}

std::shared_ptr<const server::ServingAssets> SharedAssets() {
  static const auto assets = server::LoadServingAssets(SecuredConfig());
  return assets;
}

}  // namespace

const TestCertificates& Certificates() {
  // Destroyed at exit, which removes the directory with the keys.
  static const std::unique_ptr<TestCertificates> certificates = [] {
    auto c = std::make_unique<TestCertificates>();
    const auto& dir = c->dir.path();
    const auto cnf = dir / "openssl.cnf";
    std::ofstream(cnf) << kOpensslConfig;
    MakeCa(dir, "r3pm-test-ca", cnf);
    MakeLeaf(dir, "localhost", "r3pm-test-ca", "server_ext", 2, cnf);
    MakeLeaf(dir, "r3pm-test-client", "r3pm-test-ca", "client_ext", 3, cnf);
    MakeCa(dir, "unrelated-ca", cnf);
    MakeLeaf(dir, "unrelated-client", "unrelated-ca", "client_ext", 4, cnf);
    MakeLeaf(dir, "expired-localhost", "r3pm-test-ca", "server_ext", 5, cnf, -1);
    c->ca = dir / "r3pm-test-ca.pem";
    c->server_cert = dir / "localhost.pem";
    c->server_key = dir / "localhost.key";
    c->client_cert = dir / "r3pm-test-client.pem";
    c->client_key = dir / "r3pm-test-client.key";
    c->other_ca = dir / "unrelated-ca.pem";
    c->other_client_cert = dir / "unrelated-client.pem";
    c->other_client_key = dir / "unrelated-client.key";
    c->expired_server_cert = dir / "expired-localhost.pem";
    c->expired_server_key = dir / "expired-localhost.key";
    return c;
  }();
  return *certificates;
}

server::ServerConfig SecuredConfig() {
  server::ServerConfig config = TestConfig();
  config.metrics_address = "off";
  return config;
}

std::unique_ptr<server::R3pmServer> StartSecuredServer(const server::ServerConfig& config) {
  auto server = std::make_unique<server::R3pmServer>(config);
  server->Start();
  server->SetAssets(SharedAssets());
  return server;
}

std::string LoopbackAddress(const server::R3pmServer& server) {
  return "127.0.0.1:" + std::to_string(server.port());
}

client::ConnectionSettings Connect(const server::R3pmServer& server, bool tls) {
  client::ConnectionSettings settings;
  settings.target = LoopbackAddress(server);
  if (tls) settings.tls_ca_file = Certificates().ca.string();
  return settings;
}

namespace {

void SetDeadline(grpc::ClientContext& context) {
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
}

}  // namespace

grpc::Status ListCadModels(const client::ConnectionSettings& settings, int* count) {
  auto stub = v1::Registration::NewStub(client::MakeChannel(settings));
  grpc::ClientContext context;
  SetDeadline(context);
  v1::ListCadModelsResponse response;
  const grpc::Status status = stub->ListCadModels(&context, {}, &response);
  if (count) *count = response.models_size();
  return status;
}

grpc::Status RegisterSample(const client::ConnectionSettings& settings, double* fitness) {
  auto stub = v1::Registration::NewStub(client::MakeChannel(settings));
  grpc::ClientContext context;
  SetDeadline(context);
  v1::ScanHeader header = Header(World().cad_id);
  header.mutable_options()->set_iterations(3);
  header.mutable_options()->set_points(128);
  v1::RegistrationResult result;
  const grpc::Status status =
      client::RegisterScan(*stub, context, header, World().scan.points, &result);
  if (fitness) *fitness = result.fitness();
  return status;
}

grpc::Status CheckHealth(const client::ConnectionSettings& settings, const std::string& service,
                         bool* serving) {
  auto stub = grpc::health::v1::Health::NewStub(client::MakeChannel(settings));
  grpc::ClientContext context;
  SetDeadline(context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  *serving = status.ok() && response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  return status;
}

}  // namespace r3pm::testing
