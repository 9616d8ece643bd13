#pragma once
// Sending scans: a scan becomes a header message followed by chunks of packed
// float32 xyz, so that a scan of millions of points never travels as one giant
// message (the server's message-size limit is 8 MiB by default; 65536 points
// are 768 KiB).

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

#include "r3pm/common/types.h"
#include "r3pm/v1/registration.grpc.pb.h"

namespace r3pm::client {

inline constexpr int64_t kDefaultChunkPoints = 65536;

// Calls `send` with each message of one scan: the header (and the first points)
// in the first, end_of_scan on the last. Stops early when `send` returns false.
// Returns false if it stopped early.
bool ForEachScanChunk(const v1::ScanHeader& header, const Points& points, int64_t chunk_points,
                      const std::function<bool(const v1::ScanChunk&)>& send);

// One Register call. `context` may carry a deadline.
grpc::Status RegisterScan(v1::Registration::Stub& stub, grpc::ClientContext& context,
                          const v1::ScanHeader& header, const Points& points,
                          v1::RegistrationResult* result,
                          int64_t chunk_points = kDefaultChunkPoints);

// The server's retry pushback of a refused call (the grpc-retry-pushback-ms
// trailer it sends with RESOURCE_EXHAUSTED under overload), when it sent one.
std::optional<std::chrono::milliseconds> RetryPushback(const grpc::ClientContext& context);

}  // namespace r3pm::client
