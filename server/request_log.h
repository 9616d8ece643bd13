#pragma once
// Logging through spdlog, as plain text or one JSON object per line, and the one
// line each request gets (id, cad_id, points, status, latency).

#include <cstdint>
#include <string>

#include "server/config.h"

namespace r3pm::server {

// Sets up the default logger (which the core logs to as well) and the request
// logger: both to stdout, in `format`, at `level`.
void ConfigureLogging(LogFormat format, const std::string& level);

struct RequestLogLine {
  std::string method;
  std::string request_id;
  std::string cad_id;
  std::string peer;
  uint64_t points = 0;
  const char* status = "OK";
  std::string message;  // the error message, empty on success
  double latency_ms = 0;
  double fitness = -1;  // < 0: not known (failed requests)
  std::string verdict;  // aligned | ambiguous | rejected; empty for failed requests
  double verdict_score = 0;
  std::string winner;       // the pose source of the result
  uint64_t suppressed = 0;  // lines like this one left out since the last (LogLimiter)
};

void LogRequest(const RequestLogLine& line);

}  // namespace r3pm::server
