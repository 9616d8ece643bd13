#pragma once
// The one exception type the core throws. Every message names the bad input
// (file, field, value) so a caller can show it unchanged; the code lets the
// server map it to a gRPC status without parsing text.

#include <stdexcept>
#include <string>

namespace r3pm {

enum class ErrorCode {
  kInvalidArgument,     // bad options, bad points, shapes that do not fit
  kNotFound,            // missing file, unknown CAD id
  kDataLoss,            // truncated or corrupt file, checksum mismatch
  kUnsupported,         // a format or variant this build does not read
  kFailedPrecondition,  // e.g. too few valid points left after filtering
  kCancelled,           // the caller gave up (raised by a StageHook)
  kDeadlineExceeded,    // the caller's deadline passed between stages
  kInternal,
};

const char* ToString(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

}  // namespace r3pm
