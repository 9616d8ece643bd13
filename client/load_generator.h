#pragma once
// `r3pm-client load`: many Register calls with the same scan against named
// targets, closed loop (a fixed number in flight) or open loop (a fixed arrival
// rate), always bounded in request count and/or time. Latency is measured by the
// client per call, from its first message to its status.

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "client/channel.h"
#include "client/scan_upload.h"
#include "r3pm/common/types.h"
#include "r3pm/v1/registration.pb.h"

namespace CLI {
class App;
}

namespace r3pm::client {

// Caps that catch a typo turning a run into an unbounded one.
inline constexpr int64_t kMaxLoadRequests = 10'000'000;
inline constexpr double kMaxLoadDurationS = 24 * 3600;
inline constexpr int kMaxLoadThreads = 1024;
// An open-loop request that starts later than this after its scheduled time
// counts as late: every sender was busy, or the client itself fell behind (as
// it does when it shares a few cores with the server it loads).
inline constexpr double kLateToleranceMs = 10.0;

enum class Arrivals { kPoisson, kFixed };

struct LoadSettings {
  // Bounds: no request starts after `requests` of them or after `duration_s`
  // seconds, whichever comes first; 0 = that bound is off. At least one must be
  // on. Calls in flight at the end finish (each within `timeout_s`).
  int64_t requests = 0;
  double duration_s = 0;
  // Closed loop: this many requests in flight at all times (1 when neither this
  // nor `rate` is given).
  int concurrency = 0;
  // Open loop: requests started per second, on `max_inflight` sender threads.
  double rate = 0;
  Arrivals arrivals = Arrivals::kPoisson;
  uint64_t arrival_seed = 1;  // Poisson inter-arrival times
  int max_inflight = 64;
  // Deadline of each call, so that a run ends even when a server stops answering.
  double timeout_s = 30;
  int64_t chunk_points = kDefaultChunkPoints;
};

// "" when `settings` describe a bounded, valid run; else what is wrong, naming the flag.
std::string LoadSettingsProblem(const LoadSettings& settings);

struct LatencySummary {  // milliseconds; nearest-rank percentiles
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
};

struct LoadReport {
  std::string target;
  bool open_loop = false;
  int concurrency = 0;  // closed loop
  double rate = 0;      // open loop
  Arrivals arrivals = Arrivals::kPoisson;
  int64_t requests = 0;  // started; every one has completed (succeeded + failed)
  int64_t succeeded = 0;
  int64_t failed = 0;
  std::map<std::string, int64_t> errors;  // failed calls by gRPC status code name
  double duration_s = 0;                  // first start to last completion
  std::optional<LatencySummary> latency;  // over every completed call; none without calls
  int64_t late = 0;                       // open loop: started > kLateToleranceMs late
  double max_late_ms = 0;
  // Open loop with --duration: arrivals due before its end that never started
  // (no request starts after the end, so the run stays bounded in time).
  int64_t missed = 0;

  double throughput_rps() const;  // completed calls per second of duration_s
};

// The header of request number `index` (0-based).
using HeaderForRequest = std::function<v1::ScanHeader(int64_t index)>;

// Runs the load described by `settings` (which must pass LoadSettingsProblem) on one
// channel made from `connection` (its load balancing decides how the calls spread
// over the target's addresses). Failed calls are counted, never thrown.
LoadReport RunLoad(const ConnectionSettings& connection, const LoadSettings& settings,
                   const HeaderForRequest& header, const Points& points);

LatencySummary SummarizeLatencies(std::vector<double> latencies_ms);  // non-empty

// One line: {"requests","succeeded","failed","errors":{CODE:n},"duration_s",
// "throughput_rps","latency_ms":{"p50","p90","p99","max","mean"} (null without
// calls), "concurrency" (closed loop) or "rate","arrivals","late","max_late_ms"
// (open loop) plus "missed", and "mode","target"}.
std::string LoadReportJson(const LoadReport& report);
std::string FormatLoadReport(const LoadReport& report);

// --requests --duration --concurrency --rate --arrivals --arrival-seed --max-inflight
void AddLoadFlags(CLI::App& command, LoadSettings& settings);

}  // namespace r3pm::client
