#pragma once
// The PCD header (PCL's format, versions 0.5 to 0.7): field layout, point
// count and how the data section is stored.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace r3pm::io {

enum class PcdDataKind { kAscii, kBinary, kBinaryCompressed };

struct PcdField {
  std::string name;
  std::size_t size = 4;    // bytes per value
  char type = 'F';         // F float, I signed, U unsigned
  std::size_t count = 1;   // values per point
  std::size_t offset = 0;  // bytes from the start of a point record
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0;
  std::uint64_t height = 1;
  std::uint64_t points = 0;
  std::size_t point_bytes = 0;   // one record in binary layout
  std::size_t point_values = 0;  // values per ascii line
  PcdDataKind data = PcdDataKind::kAscii;
  std::size_t body_offset = 0;
  std::size_t body_line = 1;
};

// Throws kInvalidArgument for a malformed header, kDataLoss if the file ends
// before the DATA line, kUnsupported for unknown data kinds.
PcdHeader ParsePcdHeader(const std::filesystem::path& path, std::string_view bytes);

// Index of the field, or -1.
int FindPcdField(const PcdHeader& header, std::string_view name);

}  // namespace r3pm::io
