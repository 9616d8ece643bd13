#pragma once
// Stage 1 of a request: turns the messages of one scan (header, then packed
// float32 xyz chunks) into a PointCloud, enforcing the framing rules and the
// per-scan point limit with errors that say which message broke which rule.

#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/v1/registration.pb.h"

namespace r3pm::server {

class ScanAssembler {
 public:
  explicit ScanAssembler(uint64_t max_points) : max_points_(max_points) {}

  // Takes one message. Returns true when it ends the scan (end_of_scan set).
  // Throws RequestError: INVALID_ARGUMENT for a missing or repeated header or a
  // byte count that is not whole points, RESOURCE_EXHAUSTED past the point limit.
  bool Add(const v1::ScanChunk& chunk);

  // The scan is complete: checks that it had a header and points (and as many as
  // the header announced), and hands the cloud over. Non-finite points are kept:
  // the pipeline drops and counts them.
  PointCloud TakeCloud();

  bool has_header() const { return has_header_; }
  const v1::ScanHeader& header() const { return header_; }
  v1::ScanHeader& mutable_header() { return header_; }
  uint64_t points_received() const { return coordinates_.size() / 3; }
  uint64_t messages() const { return messages_; }

 private:
  uint64_t max_points_;
  bool has_header_ = false;
  v1::ScanHeader header_;
  std::vector<float> coordinates_;  // x0 y0 z0 x1 ..., the column-major layout of Points
  uint64_t messages_ = 0;
};

}  // namespace r3pm::server
