#include "ply_header.h"

#include <charconv>
#include <utility>

#include "io_error.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

bool ParsePlyType(std::string_view name, PlyType& type) {
  static constexpr std::pair<std::string_view, PlyType> kNames[] = {
      {"char", PlyType::kInt8},       {"int8", PlyType::kInt8},       {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},     {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16},   {"uint16", PlyType::kUInt16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},     {"uint", PlyType::kUInt32},     {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32},   {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64},
  };
  for (const auto& [known, value] : kNames) {
    if (known == name) {
      type = value;
      return true;
    }
  }
  return false;
}

class HeaderLines {
 public:
  HeaderLines(const std::filesystem::path& path, std::string_view bytes)
      : path_(path), cursor_(bytes) {}

  // Splits the next header line into words; false at the end of the bytes.
  bool Next(std::vector<std::string_view>& words) {
    if (cursor_.AtEnd()) return false;
    line_ = cursor_.line();
    words.clear();
    for (;;) {
      cursor_.SkipBlanks();
      if (cursor_.AtEnd() || *cursor_.position() == '\n') break;
      words.push_back(cursor_.Token());
    }
    cursor_.SkipLine();
    return true;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    ThrowFileError(ErrorCode::kInvalidArgument, path_,
                   "bad PLY header, line " + std::to_string(line_) + ": " + what);
  }
  std::size_t offset(std::string_view bytes) const {
    return static_cast<std::size_t>(cursor_.position() - bytes.data());
  }
  std::size_t line() const { return cursor_.line(); }

 private:
  const std::filesystem::path& path_;
  TextCursor cursor_;
  std::size_t line_ = 1;
};

PlyType RequireType(HeaderLines& lines, std::string_view word) {
  PlyType type;
  if (!ParsePlyType(word, type)) lines.Fail("unknown property type '" + std::string(word) + "'");
  return type;
}

}  // namespace

std::size_t PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUInt8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

std::size_t FindPlyHeaderEnd(std::string_view bytes) {
  for (std::size_t at = bytes.find("end_header"); at != std::string_view::npos;
       at = bytes.find("end_header", at + 1)) {
    if (at != 0 && bytes[at - 1] != '\n') continue;
    std::size_t after = at + 10;
    while (after < bytes.size() &&
           (bytes[after] == ' ' || bytes[after] == '\t' || bytes[after] == '\r'))
      ++after;
    if (after == bytes.size()) return after;
    if (bytes[after] == '\n') return after + 1;
  }
  return std::string_view::npos;
}

PlyHeader ParsePlyHeader(const std::filesystem::path& path, std::string_view bytes) {
  const std::size_t end = FindPlyHeaderEnd(bytes);
  HeaderLines lines(path, bytes.substr(0, end == std::string_view::npos ? bytes.size() : end));
  std::vector<std::string_view> words;
  if (!lines.Next(words) || words.size() != 1 || words[0] != "ply")
    ThrowFileError(ErrorCode::kInvalidArgument, path, "not a PLY file (first line is not 'ply')");
  if (end == std::string_view::npos)
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "PLY header has no end_header line (file truncated or not a PLY)");

  PlyHeader header;
  bool have_format = false;
  while (lines.Next(words)) {
    if (words.empty()) continue;
    const std::string_view keyword = words[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      if (words.size() != 3) lines.Fail("expected 'format <encoding> 1.0'");
      if (words[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (words[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (words[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        ThrowFileError(ErrorCode::kUnsupported, path,
                       "unknown PLY format '" + std::string(words[1]) +
                           "' (supported: ascii, binary_little_endian, binary_big_endian)");
      }
      if (words[2] != "1.0")
        ThrowFileError(ErrorCode::kUnsupported, path,
                       "PLY version " + std::string(words[2]) + " (only 1.0 is defined)");
      have_format = true;
    } else if (keyword == "element") {
      if (words.size() != 3) lines.Fail("expected 'element <name> <count>'");
      PlyElement element;
      element.name = std::string(words[1]);
      const auto [next, ec] =
          std::from_chars(words[2].data(), words[2].data() + words[2].size(), element.count);
      if (ec != std::errc() || next != words[2].data() + words[2].size())
        lines.Fail("element count '" + std::string(Excerpt(words[2])) +
                   "' is not a non-negative integer");
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) lines.Fail("property before any element");
      PlyProperty property;
      if (words.size() == 5 && words[1] == "list") {
        property.is_list = true;
        property.count_type = RequireType(lines, words[2]);
        property.type = RequireType(lines, words[3]);
        if (property.count_type == PlyType::kFloat32 || property.count_type == PlyType::kFloat64)
          lines.Fail("list count type must be an integer type");
        property.name = std::string(words[4]);
      } else if (words.size() == 3) {
        property.type = RequireType(lines, words[1]);
        property.name = std::string(words[2]);
      } else {
        lines.Fail("expected 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else {
      lines.Fail("unknown keyword '" + std::string(Excerpt(keyword)) + "'");
    }
  }
  if (!have_format)
    ThrowFileError(ErrorCode::kInvalidArgument, path, "PLY header has no format line");
  header.body_offset = end;
  header.body_line = lines.line();
  return header;
}

}  // namespace r3pm::io
