#include "pcd_header.h"

#include <charconv>
#include <limits>

#include "io_error.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

class PcdHeaderParser {
 public:
  PcdHeaderParser(const std::filesystem::path& path, std::string_view bytes)
      : path_(path), bytes_(bytes), cursor_(bytes) {}

  PcdHeader Parse() {
    std::vector<std::string_view> words;
    for (;;) {
      if (cursor_.AtEnd())
        ThrowFileError(ErrorCode::kDataLoss, path_,
                       "PCD header has no DATA line (file truncated or not a PCD)");
      line_ = cursor_.line();
      words.clear();
      for (;;) {
        cursor_.SkipBlanks();
        if (cursor_.AtLineEnd()) break;
        words.push_back(cursor_.Token());
      }
      cursor_.SkipLine();
      if (words.empty()) continue;  // blank or '#' comment line
      const std::string_view key = words[0];
      const std::size_t n = words.size() - 1;
      if (key == "VERSION") {
        continue;  // 0.5 / .5 / 0.6 / 0.7 headers differ only in optional lines
      } else if (key == "FIELDS" || key == "COLUMNS") {
        header_.fields.resize(n);
        for (std::size_t i = 0; i < n; ++i) header_.fields[i].name = std::string(words[i + 1]);
      } else if (key == "SIZE") {
        RequirePerField(key, n);
        for (std::size_t i = 0; i < n; ++i) header_.fields[i].size = Number(words[i + 1], key);
        have_size_ = true;
      } else if (key == "TYPE") {
        RequirePerField(key, n);
        for (std::size_t i = 0; i < n; ++i) {
          if (words[i + 1].size() != 1) Fail("TYPE must be F, I or U");
          header_.fields[i].type = words[i + 1][0];
        }
        have_type_ = true;
      } else if (key == "COUNT") {
        RequirePerField(key, n);
        for (std::size_t i = 0; i < n; ++i) header_.fields[i].count = Number(words[i + 1], key);
      } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
        if (n != 1) Fail(std::string(key) + " takes one value");
        const std::uint64_t value = Number(words[1], key);
        if (key == "WIDTH") {
          header_.width = value;
          have_width_ = true;
        } else if (key == "HEIGHT") {
          header_.height = value;
        } else {
          header_.points = value;
          have_points_ = true;
        }
      } else if (key == "VIEWPOINT") {
        if (n != 7) Fail("VIEWPOINT takes 7 values (tx ty tz qw qx qy qz)");
      } else if (key == "DATA") {
        if (n != 1) Fail("DATA takes one value");
        if (words[1] == "ascii") {
          header_.data = PcdDataKind::kAscii;
        } else if (words[1] == "binary") {
          header_.data = PcdDataKind::kBinary;
        } else if (words[1] == "binary_compressed") {
          header_.data = PcdDataKind::kBinaryCompressed;
        } else {
          ThrowFileError(ErrorCode::kUnsupported, path_,
                         "unknown PCD DATA kind '" + std::string(Excerpt(words[1])) +
                             "' (supported: ascii, binary, binary_compressed)");
        }
        break;
      } else {
        Fail("unknown keyword '" + std::string(Excerpt(key)) + "'");
      }
    }
    header_.body_offset = static_cast<std::size_t>(cursor_.position() - bytes_.data());
    header_.body_line = cursor_.line();
    Finish();
    return header_;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    ThrowFileError(ErrorCode::kInvalidArgument, path_,
                   "bad PCD header, line " + std::to_string(line_) + ": " + what);
  }
  void RequirePerField(std::string_view key, std::size_t n) const {
    if (header_.fields.empty()) Fail(std::string(key) + " before FIELDS");
    if (n != header_.fields.size())
      Fail(std::string(key) + " has " + std::to_string(n) + " values for " +
           std::to_string(header_.fields.size()) + " fields");
  }
  std::uint64_t Number(std::string_view word, std::string_view key) const {
    std::uint64_t value = 0;
    const auto [next, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || next != word.data() + word.size())
      Fail(std::string(key) + " value '" + std::string(Excerpt(word)) +
           "' is not a non-negative integer");
    return value;
  }

  // COUNT may be missing (0.5 headers): one value per field.
  void Finish() {
    if (header_.fields.empty()) Fail("no FIELDS line before DATA");
    if (!have_size_ || !have_type_) Fail("SIZE and TYPE lines are required");
    std::size_t offset = 0;
    std::size_t values = 0;
    constexpr std::size_t kMaxCount = 1 << 20;
    for (auto& field : header_.fields) {
      const bool valid_size =
          field.type == 'F' ? (field.size == 4 || field.size == 8)
          : (field.type == 'I' || field.type == 'U')
              ? (field.size == 1 || field.size == 2 || field.size == 4 || field.size == 8)
              : false;
      if (!valid_size)
        Fail("field '" + field.name + "' has TYPE " + std::string(1, field.type) + " with SIZE " +
             std::to_string(field.size) + " (expected F 4/8, I or U 1/2/4/8)");
      if (field.count == 0 || field.count > kMaxCount)
        Fail("field '" + field.name + "' has COUNT " + std::to_string(field.count));
      field.offset = offset;
      offset += field.size * field.count;
      values += field.count;
    }
    header_.point_bytes = offset;
    header_.point_values = values;
    if (!have_width_ && !have_points_) Fail("neither WIDTH nor POINTS given");
    if (!have_width_) {
      header_.width = header_.points;
      header_.height = 1;
    }
    if (header_.height != 0 &&
        header_.width > std::numeric_limits<std::uint64_t>::max() / header_.height)
      Fail("WIDTH x HEIGHT overflows");
    if (!have_points_) header_.points = header_.width * header_.height;
    if (header_.points != header_.width * header_.height)
      Fail("POINTS " + std::to_string(header_.points) + " is not WIDTH x HEIGHT = " +
           std::to_string(header_.width) + " x " + std::to_string(header_.height));
  }

  const std::filesystem::path& path_;
  std::string_view bytes_;
  TextCursor cursor_;
  std::size_t line_ = 1;
  PcdHeader header_;
  bool have_size_ = false;
  bool have_type_ = false;
  bool have_width_ = false;
  bool have_points_ = false;
};

}  // namespace

PcdHeader ParsePcdHeader(const std::filesystem::path& path, std::string_view bytes) {
  return PcdHeaderParser(path, bytes).Parse();
}

int FindPcdField(const PcdHeader& header, std::string_view name) {
  for (std::size_t i = 0; i < header.fields.size(); ++i)
    if (header.fields[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace r3pm::io
