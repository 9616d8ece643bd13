#include "server/transport_security.h"

#include <grpcpp/security/server_credentials.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <spdlog/spdlog.h>

#include <vector>

#include "r3pm/common/error.h"
#include "server/security_file.h"

namespace r3pm::server {

namespace {

struct BioFree {
  void operator()(BIO* bio) const { BIO_free(bio); }
};
struct X509Free {
  void operator()(X509* cert) const { X509_free(cert); }
};
struct KeyFree {
  void operator()(EVP_PKEY* key) const { EVP_PKEY_free(key); }
};
using BioPtr = std::unique_ptr<BIO, BioFree>;
using X509Ptr = std::unique_ptr<X509, X509Free>;
using KeyPtr = std::unique_ptr<EVP_PKEY, KeyFree>;

BioPtr MemoryBio(const std::string& text) {
  return BioPtr(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
}

// OpenSSL's reason for the last failure, e.g. "bad base64 decode".
std::string OpenSslReason() {
  const unsigned long code = ERR_peek_last_error();
  const char* reason = code ? ERR_reason_error_string(code) : nullptr;
  ERR_clear_error();
  return reason ? reason : "unknown error";
}

std::string Named(const std::string& what, const std::filesystem::path& path) {
  return "the " + what + " '" + path.string() + "'";
}

// Every certificate in `pem`; at least one, none corrupt.
std::vector<X509Ptr> ParseCertificates(const std::string& pem, const std::string& what,
                                       const std::filesystem::path& path) {
  BioPtr bio = MemoryBio(pem);
  std::vector<X509Ptr> certificates;
  ERR_clear_error();
  while (X509* cert = PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr)) {
    certificates.emplace_back(cert);
  }
  // The loop ends with "no start line" at the end of the input; anything else is a
  // broken block, which gRPC would refuse at bind time without naming the file.
  const unsigned long last = ERR_peek_last_error();
  if (last != 0 && ERR_GET_REASON(last) != PEM_R_NO_START_LINE) {
    throw Error(ErrorCode::kInvalidArgument,
                Named(what, path) + " has a corrupt PEM certificate: " + OpenSslReason());
  }
  ERR_clear_error();
  if (certificates.empty()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        Named(what, path) + " holds no PEM certificate (a '-----BEGIN CERTIFICATE-----' block)");
  }
  return certificates;
}

KeyPtr ParsePrivateKey(const std::string& pem, const std::filesystem::path& path) {
  BioPtr bio = MemoryBio(pem);
  ERR_clear_error();
  // No passphrase callback: OpenSSL's default one would prompt on the terminal,
  // and gRPC cannot use an encrypted key anyway.
  pem_password_cb* no_passphrase = [](char*, int, int, void*) { return 0; };
  EVP_PKEY* key = PEM_read_bio_PrivateKey(bio.get(), nullptr, no_passphrase, nullptr);
  if (!key) {
    throw Error(ErrorCode::kInvalidArgument,
                Named("TLS private key (--tls-key)", path) +
                    " holds no unencrypted PEM private key: " + OpenSslReason());
  }
  return KeyPtr(key);
}

std::string Describe(const X509* cert) {
  char subject[256];
  X509_NAME_oneline(X509_get_subject_name(cert), subject, sizeof subject);
  BioPtr bio(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(bio.get(), X509_get0_notAfter(cert));
  char* text = nullptr;
  const long length = BIO_get_mem_data(bio.get(), &text);
  return std::string(subject) + ", valid until " + std::string(text, static_cast<size_t>(length));
}

}  // namespace

std::string TransportDescription(const ServerConfig& config) {
  if (config.tls_cert.empty()) return "plaintext";
  return config.tls_client_ca.empty() ? "TLS" : "mutual TLS";
}

std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const ServerConfig& config) {
  config.CheckSecurity();
  if (config.tls_cert.empty()) return grpc::InsecureServerCredentials();

  const std::string cert_what = "TLS certificate (--tls-cert)";
  const std::string cert_pem = ReadSecurityFile(config.tls_cert, cert_what, false);
  const std::string key_pem = ReadSecurityFile(config.tls_key, "TLS private key (--tls-key)", true);
  const std::vector<X509Ptr> chain = ParseCertificates(cert_pem, cert_what, config.tls_cert);
  const KeyPtr key = ParsePrivateKey(key_pem, config.tls_key);
  if (X509_check_private_key(chain.front().get(), key.get()) != 1) {
    ERR_clear_error();
    throw Error(ErrorCode::kInvalidArgument, "the private key '" + config.tls_key.string() +
                                                 "' does not belong to the certificate '" +
                                                 config.tls_cert.string() + "'");
  }
  // An expired certificate fails every handshake; better to say so once, here.
  if (X509_cmp_current_time(X509_get0_notAfter(chain.front().get())) < 0) {
    throw Error(ErrorCode::kInvalidArgument, Named(cert_what, config.tls_cert) + " has expired (" +
                                                 Describe(chain.front().get()) + ")");
  }
  spdlog::info("TLS certificate {}: {}", config.tls_cert.string(), Describe(chain.front().get()));

  grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back({key_pem, cert_pem});
  if (!config.tls_client_ca.empty()) {
    const std::string ca_what = "TLS client CA (--tls-client-ca)";
    options.pem_root_certs = ReadSecurityFile(config.tls_client_ca, ca_what, false);
    const auto authorities =
        ParseCertificates(options.pem_root_certs, ca_what, config.tls_client_ca);
    spdlog::info("mutual TLS: client certificates must be signed by one of {} CA(s) in {}",
                 authorities.size(), config.tls_client_ca.string());
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace r3pm::server
