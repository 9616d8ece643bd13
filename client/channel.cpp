#include "client/channel.h"

#include <grpcpp/security/credentials.h>
#include <grpcpp/support/client_interceptor.h>

#include <CLI/CLI.hpp>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

namespace r3pm::client {

namespace {

std::string ReadFileNamed(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read the " + what + " '" + path + "'");
  std::string text{std::istreambuf_iterator<char>(in), {}};
  if (in.bad()) throw std::invalid_argument("cannot read the " + what + " '" + path + "'");
  return text;
}

// gRPC checks the PEM itself, but only when the connection is made, and reports a
// failed handshake; the name of the bad file is more useful.
std::string ReadPem(const std::string& path, const std::string& what) {
  std::string text = ReadFileNamed(path, what);
  if (text.find("-----BEGIN ") == std::string::npos) {
    throw std::invalid_argument("the " + what + " '" + path + "' is not a PEM file");
  }
  return text;
}

std::string Trim(std::string text) {
  const auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!text.empty() && space(text.back())) text.pop_back();
  size_t begin = 0;
  while (begin < text.size() && space(text[begin])) ++begin;
  return text.substr(begin);
}

// The token to send, "" for none.
std::string BearerToken(const ConnectionSettings& settings) {
  if (!settings.token.empty() && !settings.token_file.empty()) {
    throw std::invalid_argument(
        "the bearer token is given twice, by --token-file and by R3PM_TOKEN; give one");
  }
  std::string source = "R3PM_TOKEN";
  std::string token = settings.token;
  if (!settings.token_file.empty()) {
    source = "the token file '" + settings.token_file + "'";
    token = ReadFileNamed(settings.token_file, "token file (--token-file)");
  } else if (token.empty()) {
    return "";
  }
  token = Trim(token);
  if (token.empty()) throw std::invalid_argument("the bearer token in " + source + " is empty");
  for (char c : token) {
    if (c < 0x21 || c > 0x7e) {
      throw std::invalid_argument("the bearer token in " + source +
                                  " has a character that is not printable ASCII");
    }
  }
  return token;
}

// With TLS: call credentials, attached by gRPC once the server's certificate checked out.
class BearerTokenPlugin final : public grpc::MetadataCredentialsPlugin {
 public:
  explicit BearerTokenPlugin(std::string header) : header_(std::move(header)) {}
  bool IsBlocking() const override { return false; }  // no I/O: the token is in memory
  const char* GetType() const override { return "r3pm-bearer-token"; }
  grpc::Status GetMetadata(grpc::string_ref /*service_url*/, grpc::string_ref /*method_name*/,
                           const grpc::AuthContext& /*channel_auth_context*/,
                           std::multimap<grpc::string, grpc::string>* metadata) override {
    metadata->insert({"authorization", header_});
    return grpc::Status::OK;
  }

 private:
  const std::string header_;
};

// Without TLS gRPC refuses call credentials, so the header is added by an
// interceptor on the same channel instead.
class BearerTokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerTokenInterceptor(std::string header) : header_(std::move(header)) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({"authorization", header_});
    }
    methods->Proceed();
  }

 private:
  const std::string header_;
};

class BearerTokenInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerTokenInterceptorFactory(std::string header) : header_(std::move(header)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* /*info*/) override {
    return new BearerTokenInterceptor(header_);
  }

 private:
  const std::string header_;
};

}  // namespace

bool ConnectionSettings::UsesTls() const {
  return tls || !tls_ca_file.empty() || !tls_cert_file.empty() || !tls_key_file.empty() ||
         !tls_server_name.empty();
}

std::string ServiceConfigJson(const ConnectionSettings& settings) {
  if (settings.load_balancing != "pick_first" && settings.load_balancing != "round_robin")
    throw std::invalid_argument("load balancing must be pick_first or round_robin, not '" +
                                settings.load_balancing + "'");
  if (settings.max_attempts < 1 || settings.max_attempts > 5)
    throw std::invalid_argument("max attempts must be in 1..5 (gRPC caps retries at 5)");
  nlohmann::json config = {
      {"loadBalancingConfig", {{{settings.load_balancing, nlohmann::json::object()}}}}};
  if (settings.max_attempts > 1) {
    config["methodConfig"] = {{{"name", {{{"service", "r3pm.v1.Registration"}}}},
                               {"retryPolicy",
                                {{"maxAttempts", settings.max_attempts},
                                 {"initialBackoff", "0.05s"},
                                 {"maxBackoff", "1s"},
                                 {"backoffMultiplier", 2},
                                 {"retryableStatusCodes", {"UNAVAILABLE"}}}}}};
  }
  return config.dump();
}

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionSettings& settings) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  args.SetServiceConfigJSON(ServiceConfigJson(settings));
  if (settings.max_attempts > 1) args.SetInt(GRPC_ARG_ENABLE_RETRIES, 1);

  const std::string token = BearerToken(settings);
  const std::string header = "Bearer " + token;
  if (!settings.UsesTls()) {
    if (token.empty()) {
      return grpc::CreateCustomChannel(settings.target, grpc::InsecureChannelCredentials(), args);
    }
    std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> factories;
    factories.push_back(std::make_unique<BearerTokenInterceptorFactory>(header));
    return grpc::experimental::CreateCustomChannelWithInterceptors(
        settings.target, grpc::InsecureChannelCredentials(), args, std::move(factories));
  }

  if (settings.tls_cert_file.empty() != settings.tls_key_file.empty()) {
    throw std::invalid_argument(
        "--tls-cert and --tls-key go together (mutual TLS); only " +
        std::string(settings.tls_cert_file.empty() ? "the key" : "the certificate") + " was given");
  }
  grpc::SslCredentialsOptions tls;
  if (!settings.tls_ca_file.empty())
    tls.pem_root_certs = ReadPem(settings.tls_ca_file, "CA file (--tls-ca)");
  if (!settings.tls_cert_file.empty()) {
    tls.pem_cert_chain = ReadPem(settings.tls_cert_file, "client certificate (--tls-cert)");
    tls.pem_private_key = ReadPem(settings.tls_key_file, "client key (--tls-key)");
  }
  if (!settings.tls_server_name.empty()) args.SetSslTargetNameOverride(settings.tls_server_name);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::SslCredentials(tls);
  if (!token.empty()) {
    credentials = grpc::CompositeChannelCredentials(
        credentials,
        grpc::MetadataCredentialsFromPlugin(std::make_unique<BearerTokenPlugin>(header)));
  }
  return grpc::CreateCustomChannel(settings.target, credentials, args);
}

void AddConnectionFlags(CLI::App& app, ConnectionSettings& settings) {
  app.add_option("--server", settings.target,
                 "Server address host:port, or a gRPC target URI (dns:///host:port, "
                 "ipv4:host:port,host:port)")
      ->envname("R3PM_SERVER")
      ->capture_default_str();
  app.add_flag("--tls", settings.tls,
               "Connect with TLS (implied by the other --tls-* flags); without --tls-ca the "
               "server is verified against gRPC's default root certificates");
  app.add_option("--tls-ca", settings.tls_ca_file,
                 "PEM CA certificates to verify the server's certificate with")
      ->envname("R3PM_CLIENT_TLS_CA");
  app.add_option("--tls-cert", settings.tls_cert_file,
                 "PEM client certificate chain, for servers that require mutual TLS")
      ->envname("R3PM_CLIENT_TLS_CERT");
  app.add_option("--tls-key", settings.tls_key_file, "PEM private key of --tls-cert")
      ->envname("R3PM_CLIENT_TLS_KEY");
  app.add_option("--tls-server-name", settings.tls_server_name,
                 "Name the server's certificate must carry, when it is not the --server host")
      ->envname("R3PM_CLIENT_TLS_SERVER_NAME");
  app.add_option("--token-file", settings.token_file,
                 "File holding the bearer token sent with every call (or set R3PM_TOKEN to the "
                 "token)")
      ->envname("R3PM_TOKEN_FILE");
  app.add_option("--lb", settings.load_balancing,
                 "Load balancing over the target's addresses: pick_first or round_robin")
      ->check(CLI::IsMember({"pick_first", "round_robin"}))
      ->capture_default_str();
  app.add_option_function<int>(
         "--retries", [&settings](const int& retries) { settings.max_attempts = 1 + retries; },
         "Retries of a call that fails with UNAVAILABLE (a replica went away), 0..4")
      ->check(CLI::Range(0, 4));
  if (const char* token = std::getenv("R3PM_TOKEN")) settings.token = token;
}

}  // namespace r3pm::client
