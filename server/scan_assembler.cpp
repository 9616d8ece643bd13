#include "server/scan_assembler.h"

#include <bit>
#include <cstring>
#include <string>

#include "server/status_mapping.h"

namespace r3pm::server {

// The wire format is little-endian float32; on such hosts the bytes are copied as-is.
static_assert(std::endian::native == std::endian::little, "big-endian hosts need a byte swap");

namespace {

constexpr size_t kBytesPerPoint = 3 * sizeof(float);

std::string Ordinal(uint64_t n) {
  return "message " + std::to_string(n);
}

}  // namespace

bool ScanAssembler::Add(const v1::ScanChunk& chunk) {
  ++messages_;
  if (chunk.has_header()) {
    if (has_header_) {
      throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                         "repeated header: " + Ordinal(messages_) +
                             " of the scan carries a second header (only the first message may)");
    }
    has_header_ = true;
    header_ = chunk.header();
    if (header_.expected_points() > max_points_) {
      throw RequestError(grpc::StatusCode::RESOURCE_EXHAUSTED,
                         "scan announces " + std::to_string(header_.expected_points()) +
                             " points, more than this server's limit of " +
                             std::to_string(max_points_));
    }
    coordinates_.reserve(3 * header_.expected_points());
  } else if (!has_header_) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "missing header: the first message of a scan must carry the header "
                       "(cad_id, options)");
  }

  const std::string& bytes = chunk.points_xyz();
  if (bytes.size() % kBytesPerPoint != 0) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "points_xyz of " + Ordinal(messages_) + " has " +
                           std::to_string(bytes.size()) +
                           " bytes, not a multiple of 12 (x, y, z as float32)");
  }
  const uint64_t points = bytes.size() / kBytesPerPoint;
  if (points_received() + points > max_points_) {
    throw RequestError(grpc::StatusCode::RESOURCE_EXHAUSTED,
                       "scan has more than this server's limit of " + std::to_string(max_points_) +
                           " points (" + std::to_string(points_received() + points) +
                           " received by " + Ordinal(messages_) + ")");
  }
  const size_t old_size = coordinates_.size();
  coordinates_.resize(old_size + 3 * points);
  if (points > 0) std::memcpy(coordinates_.data() + old_size, bytes.data(), bytes.size());
  return chunk.end_of_scan();
}

PointCloud ScanAssembler::TakeCloud() {
  if (!has_header_) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "missing header: the scan ended before any message arrived (gRPC drops a "
                       "message it cannot parse, e.g. a string field such as cad_id that is not "
                       "valid UTF-8, or one over the server's size limit, before it arrives)");
  }
  const uint64_t n = points_received();
  if (n == 0) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "empty scan: no points arrived for cad_id '" + header_.cad_id() + "'");
  }
  if (header_.expected_points() != 0 && header_.expected_points() != n) {
    throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                       "truncated scan: the header announced " +
                           std::to_string(header_.expected_points()) + " points but " +
                           std::to_string(n) + " arrived");
  }
  PointCloud cloud;
  cloud.points = Eigen::Map<const Points>(coordinates_.data(), 3, static_cast<Eigen::Index>(n));
  coordinates_.clear();
  coordinates_.shrink_to_fit();
  return cloud;
}

}  // namespace r3pm::server
