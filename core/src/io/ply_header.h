#pragma once
// The PLY header: format, elements and their properties, where the body starts.
// Kept apart from the body reader because HasFaces only needs this part.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace r3pm::io {

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };
enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::size_t PlyTypeSize(PlyType type);

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the value, or of each list item
  bool is_list = false;
  PlyType count_type = PlyType::kUInt8;  // lists only
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  // first byte after the end_header line
  std::size_t body_line = 1;    // line number of that byte (ascii messages)
};

// Offset just past the "end_header" line, or npos if the text has none.
std::size_t FindPlyHeaderEnd(std::string_view bytes);

// Throws kInvalidArgument for anything that is not a well-formed header,
// kDataLoss if the file ends inside it, kUnsupported for unknown variants.
PlyHeader ParsePlyHeader(const std::filesystem::path& path, std::string_view bytes);

}  // namespace r3pm::io
