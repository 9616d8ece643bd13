#include "server/bearer_token.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <algorithm>
#include <cctype>
#include <string_view>

#include "r3pm/common/error.h"
#include "server/security_file.h"

namespace r3pm::server {

namespace {

std::array<unsigned char, 32> Sha256(std::string_view text) {
  std::array<unsigned char, 32> digest;
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest.data());
  return digest;
}

std::string_view Trim(std::string_view text) {
  const auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!text.empty() && space(text.front())) text.remove_prefix(1);
  while (!text.empty() && space(text.back())) text.remove_suffix(1);
  return text;
}

bool StartsWithBearer(std::string_view value) {
  constexpr std::string_view kScheme = "bearer ";
  if (value.size() < kScheme.size()) return false;
  // The scheme is case-insensitive (RFC 7235 section 2.1).
  return std::equal(kScheme.begin(), kScheme.end(), value.begin(), [](char a, char b) {
    return a == std::tolower(static_cast<unsigned char>(b));
  });
}

}  // namespace

std::string LoadBearerToken(const ServerConfig& config) {
  config.CheckSecurity();
  std::string source;
  std::string token;
  if (!config.auth_token_file.empty()) {
    source = "the bearer token file '" + config.auth_token_file.string() + "'";
    token = std::string(Trim(
        ReadSecurityFile(config.auth_token_file, "bearer token file (--auth-token-file)", true)));
  } else if (!config.auth_token.empty()) {
    source = "R3PM_AUTH_TOKEN";
    token = std::string(Trim(config.auth_token));
  } else {
    return "";
  }
  if (token.size() < kMinBearerTokenLength) {
    throw Error(ErrorCode::kInvalidArgument,
                "the bearer token in " + source + " has " + std::to_string(token.size()) +
                    " characters; at least " + std::to_string(kMinBearerTokenLength) +
                    " are required (e.g. openssl rand -hex 32)");
  }
  const auto bad =
      std::find_if(token.begin(), token.end(), [](char c) { return c < 0x21 || c > 0x7e; });
  if (bad != token.end()) {
    throw Error(ErrorCode::kInvalidArgument, "the bearer token in " + source +
                                                 " has a character that is not printable ASCII "
                                                 "(at position " +
                                                 std::to_string(bad - token.begin()) +
                                                 "); a header cannot carry it");
  }
  return token;
}

BearerTokenCheck::BearerTokenCheck(const std::string& token)
    : required_(true), digest_(Sha256(token)) {}

grpc::Status BearerTokenCheck::Check(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  if (!required_) return grpc::Status::OK;
  const auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return {grpc::StatusCode::UNAUTHENTICATED,
            "this server requires a bearer token: send the metadata 'authorization: Bearer "
            "<token>' (r3pm-client --token-file FILE or R3PM_TOKEN)"};
  }
  const std::string_view value(it->second.data(), it->second.size());
  if (!StartsWithBearer(value)) {
    return {grpc::StatusCode::UNAUTHENTICATED,
            "the authorization metadata must have the form 'Bearer <token>'"};
  }
  const auto presented = Sha256(Trim(value.substr(7)));
  // Equal-length digests and CRYPTO_memcmp: the comparison takes the same time
  // wherever the first difference is.
  if (CRYPTO_memcmp(presented.data(), digest_.data(), digest_.size()) != 0) {
    return {grpc::StatusCode::UNAUTHENTICATED, "the bearer token is not valid for this server"};
  }
  return grpc::Status::OK;
}

}  // namespace r3pm::server
