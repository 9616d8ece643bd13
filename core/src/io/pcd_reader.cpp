// PCD body. Binary data is one record per point (AoS); binary_compressed is
// an LZF block of the same bytes laid out field by field (SoA: all x, then all
// y, ...), so both are read through a per-field base pointer and stride.

#include <cstring>
#include <vector>

#include "byte_order.h"
#include "io_error.h"
#include "pcd_header.h"
#include "r3pm/io/lzf.h"
#include "readers.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

// x, y, z and (optionally) normal_x, normal_y, normal_z: which fields to keep.
struct PcdRoles {
  int field[6] = {-1, -1, -1, -1, -1, -1};
  bool has_normals = false;
  int slots() const { return has_normals ? 6 : 3; }
};

PcdRoles FindRoles(const std::filesystem::path& path, const PcdHeader& header) {
  static constexpr const char* kNames[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  PcdRoles roles;
  for (int s = 0; s < 6; ++s) {
    roles.field[s] = FindPcdField(header, kNames[s]);
    if (roles.field[s] >= 0 && header.fields[roles.field[s]].count != 1)
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     std::string("PCD field '") + kNames[s] + "' must have COUNT 1");
  }
  for (int s = 0; s < 3; ++s)
    if (roles.field[s] < 0)
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     std::string("PCD has no field '") + kNames[s] + "'");
  roles.has_normals = roles.field[3] >= 0 && roles.field[4] >= 0 && roles.field[5] >= 0;
  return roles;
}

float LoadPcdValue(const unsigned char* at, const PcdField& field) {
  switch (field.type) {
    case 'F':
      return field.size == 4 ? LoadLittleEndian<float>(at)
                             : static_cast<float>(LoadLittleEndian<double>(at));
    case 'I':
      switch (field.size) {
        case 1:
          return LoadLittleEndian<std::int8_t>(at);
        case 2:
          return LoadLittleEndian<std::int16_t>(at);
        case 4:
          return static_cast<float>(LoadLittleEndian<std::int32_t>(at));
        default:
          return static_cast<float>(LoadLittleEndian<std::int64_t>(at));
      }
    default:
      switch (field.size) {
        case 1:
          return LoadLittleEndian<std::uint8_t>(at);
        case 2:
          return LoadLittleEndian<std::uint16_t>(at);
        case 4:
          return static_cast<float>(LoadLittleEndian<std::uint32_t>(at));
        default:
          return static_cast<float>(LoadLittleEndian<std::uint64_t>(at));
      }
  }
}

MeshData Allocate(const PcdHeader& header, const PcdRoles& roles) {
  MeshData data;
  const auto n = static_cast<Eigen::Index>(header.points);
  data.vertices.resize(3, n);
  data.normals.resize(3, roles.has_normals ? n : 0);
  return data;
}

void Store(MeshData& data, Eigen::Index i, const float* values, bool has_normals) {
  data.vertices.col(i) = Eigen::Vector3f(values[0], values[1], values[2]);
  if (has_normals) data.normals.col(i) = Eigen::Vector3f(values[3], values[4], values[5]);
}

// `soa`: field-by-field layout (decompressed binary_compressed data).
MeshData ReadBinaryRecords(const PcdHeader& header, const PcdRoles& roles,
                           const unsigned char* records, bool soa) {
  MeshData data = Allocate(header, roles);
  const unsigned char* base[6];
  std::size_t stride[6];
  for (int s = 0; s < roles.slots(); ++s) {
    const PcdField& field = header.fields[roles.field[s]];
    base[s] = records + (soa ? field.offset * header.points : field.offset);
    stride[s] = soa ? field.size * field.count : header.point_bytes;
  }
  float values[6];
  for (std::uint64_t i = 0; i < header.points; ++i) {
    for (int s = 0; s < roles.slots(); ++s)
      values[s] = LoadPcdValue(base[s] + i * stride[s], header.fields[roles.field[s]]);
    Store(data, static_cast<Eigen::Index>(i), values, roles.has_normals);
  }
  return data;
}

MeshData ReadBinary(const std::filesystem::path& path, const PcdHeader& header,
                    const PcdRoles& roles, std::string_view body) {
  if (header.points > body.size() / header.point_bytes)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary data truncated: " + std::to_string(header.points) + " points of " +
                       std::to_string(header.point_bytes) + " bytes need " +
                       (header.points > UINT64_MAX / header.point_bytes
                            ? std::string("more than 2^64")
                            : std::to_string(header.points * header.point_bytes)) +
                       " bytes, got " + std::to_string(body.size()));
  return ReadBinaryRecords(header, roles, reinterpret_cast<const unsigned char*>(body.data()),
                           false);
}

MeshData ReadCompressed(const std::filesystem::path& path, const PcdHeader& header,
                        const PcdRoles& roles, std::string_view body) {
  if (body.size() < 8)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary_compressed data truncated: expected an 8-byte size header, got " +
                       std::to_string(body.size()) + " bytes");
  const auto* bytes = reinterpret_cast<const unsigned char*>(body.data());
  const std::uint32_t compressed_size = LoadLittleEndian<std::uint32_t>(bytes);
  const std::uint32_t uncompressed_size = LoadLittleEndian<std::uint32_t>(bytes + 4);
  if (compressed_size > body.size() - 8)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary_compressed data truncated: expected " + std::to_string(compressed_size) +
                       " compressed bytes, got " + std::to_string(body.size() - 8));
  if (header.points > UINT32_MAX / header.point_bytes ||
      uncompressed_size != header.points * header.point_bytes)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary_compressed block holds " + std::to_string(uncompressed_size) +
                       " bytes but the header's " + std::to_string(header.points) + " points of " +
                       std::to_string(header.point_bytes) + " bytes need " +
                       std::to_string(header.points * header.point_bytes));
  // An LZF back-reference of 3 input bytes yields at most 264 output bytes.
  if (uncompressed_size / 88 > compressed_size)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary_compressed block of " + std::to_string(compressed_size) +
                       " bytes cannot decompress to the declared " +
                       std::to_string(uncompressed_size) + " bytes");
  std::vector<std::uint8_t> records(uncompressed_size);
  try {
    LzfDecompress({bytes + 8, compressed_size}, records);
  } catch (const Error& error) {
    ThrowFileError(error.code(), path, std::string("binary_compressed data: ") + error.what());
  }
  return ReadBinaryRecords(header, roles, records.data(), true);
}

MeshData ReadAscii(const std::filesystem::path& path, const PcdHeader& header,
                   const PcdRoles& roles, std::string_view body) {
  // Each value takes at least one character and a separator.
  if (header.points > (body.size() + 1) / (2 * header.point_values))
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "ascii data truncated: " + std::to_string(header.points) +
                       " points declared but only " + std::to_string(body.size()) +
                       " characters of data");
  // Slot (0..5) of each value on a line, -1 for values that are skipped.
  std::vector<int> slot_of_value;
  for (std::size_t f = 0; f < header.fields.size(); ++f) {
    int slot = -1;
    for (int s = 0; s < roles.slots(); ++s)
      if (roles.field[s] == static_cast<int>(f)) slot = s;
    slot_of_value.insert(slot_of_value.end(), header.fields[f].count, slot);
  }
  MeshData data = Allocate(header, roles);
  TextCursor cursor(body, header.body_line);
  float values[6] = {};
  const std::string expected = std::to_string(header.point_values);
  for (std::uint64_t i = 0; i < header.points; ++i) {
    cursor.SkipWhitespace();
    if (cursor.AtEnd())
      ThrowFileError(ErrorCode::kDataLoss, path,
                     "ascii data truncated: expected " + std::to_string(header.points) +
                         " point lines, got " + std::to_string(i));
    for (std::size_t v = 0; v < slot_of_value.size(); ++v) {
      cursor.SkipBlanks();
      if (cursor.AtLineEnd())
        ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "line " + std::to_string(cursor.line()) + " has " + std::to_string(v) +
                           " values, expected " + expected);
      if (slot_of_value[v] < 0) {
        cursor.Token();
      } else if (!cursor.Parse(values[slot_of_value[v]])) {
        ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "line " + std::to_string(cursor.line()) + ": '" +
                           std::string(Excerpt(cursor.Token())) + "' is not a number");
      }
    }
    cursor.SkipBlanks();
    if (!cursor.AtLineEnd())
      ThrowFileError(
          ErrorCode::kInvalidArgument, path,
          "line " + std::to_string(cursor.line()) + " has more than " + expected + " values");
    Store(data, static_cast<Eigen::Index>(i), values, roles.has_normals);
    cursor.SkipLine();
  }
  cursor.SkipWhitespace();
  if (!cursor.AtEnd())
    ThrowFileError(ErrorCode::kInvalidArgument, path,
                   "line " + std::to_string(cursor.line()) + ": more data lines than POINTS " +
                       std::to_string(header.points));
  return data;
}

}  // namespace

MeshData ReadPcdBytes(const std::filesystem::path& path, std::string_view bytes) {
  const PcdHeader header = ParsePcdHeader(path, bytes);
  const PcdRoles roles = FindRoles(path, header);
  if (header.points == 0)
    ThrowFileError(ErrorCode::kInvalidArgument, path, "no vertices (POINTS 0)");
  if (header.points > static_cast<std::uint64_t>(INT32_MAX))
    ThrowFileError(ErrorCode::kUnsupported, path, "more than 2^31 points");
  const std::string_view body = bytes.substr(header.body_offset);
  switch (header.data) {
    case PcdDataKind::kAscii:
      return ReadAscii(path, header, roles, body);
    case PcdDataKind::kBinary:
      return ReadBinary(path, header, roles, body);
    case PcdDataKind::kBinaryCompressed:
      return ReadCompressed(path, header, roles, body);
  }
  return {};
}

}  // namespace r3pm::io
