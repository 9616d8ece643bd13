#pragma once
// How failures become gRPC statuses. The core throws r3pm::Error with a code;
// the server's own checks throw RequestError with the gRPC code directly.
// Messages pass through unchanged: they already name the bad input.

#include <grpcpp/support/status.h>

#include <exception>
#include <stdexcept>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm::server {

// A request the server refuses before or around the pipeline (framing, limits).
class RequestError : public std::runtime_error {
 public:
  RequestError(grpc::StatusCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  grpc::StatusCode code() const { return code_; }

 private:
  grpc::StatusCode code_;
};

grpc::StatusCode ToGrpcCode(ErrorCode code);

// The status for the exception currently being handled (call inside a catch block),
// or for `error`. Unknown exceptions become INTERNAL, std::bad_alloc RESOURCE_EXHAUSTED.
grpc::Status StatusFromException(std::exception_ptr error);

}  // namespace r3pm::server
