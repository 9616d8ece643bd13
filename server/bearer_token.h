#pragma once
// The optional shared-secret check in front of r3pm.v1: every call carries the
// metadata "authorization: Bearer <token>". The server keeps only the token's
// SHA-256 and compares digests in constant time, so neither the time a wrong
// guess takes nor its length tells anything about the token.

#include <grpcpp/support/status.h>
#include <grpcpp/support/string_ref.h>

#include <array>
#include <map>
#include <string>

#include "server/config.h"

namespace r3pm::server {

// Shorter tokens are refused: a shared secret that can be guessed protects nothing.
inline constexpr size_t kMinBearerTokenLength = 16;

// The token `config` names (auth_token_file, or auth_token from R3PM_AUTH_TOKEN),
// surrounding whitespace dropped (a file usually ends with a newline); "" when
// there is none. Throws r3pm::Error naming the file or the variable when the file
// cannot be read or the token is shorter than kMinBearerTokenLength or has a
// character a header cannot carry (only printable ASCII without spaces).
std::string LoadBearerToken(const ServerConfig& config);

class BearerTokenCheck {
 public:
  BearerTokenCheck() = default;  // no token required: every call passes
  explicit BearerTokenCheck(const std::string& token);

  bool required() const { return required_; }
  // OK, or UNAUTHENTICATED saying whether the token is missing, malformed or wrong.
  grpc::Status Check(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;

 private:
  bool required_ = false;
  std::array<unsigned char, 32> digest_{};  // SHA-256 of the token
};

}  // namespace r3pm::server
