// Text clouds (.xyz .txt .pts .csv): one point per line, "x y z [nx ny nz]",
// separated by blanks or commas. Tolerated because real exports have them: a
// first line of column names, a first line holding only the point count (the
// Leica .pts convention), '#' comments, blank lines, and for .pts the
// "x y z intensity [r g b]" columns (4 or 7 values, positions only).

#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include "io_error.h"
#include "readers.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

// Numbers on the current line, up to `max`; false if a token is not a number.
// The cursor ends at the line end, or at the first bad token.
bool ParseLine(TextCursor& cursor, float* values, int max, int& count) {
  count = 0;
  for (;;) {
    cursor.SkipBlanks();
    if (cursor.AtLineEnd()) return true;
    float value;
    if (!cursor.Parse(value)) return false;
    if (count < max) values[count] = value;
    ++count;
  }
}

bool AllowedColumnCount(int count, bool is_pts) {
  return count == 3 || count == 6 || (is_pts && (count == 4 || count == 7));
}

}  // namespace

MeshData ReadTextCloudBytes(const std::filesystem::path& path, std::string_view bytes) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool is_pts = extension == ".pts";
  const bool commas = bytes.find(',') != std::string_view::npos;
  TextCursor cursor(bytes, 1, commas);

  std::vector<float> xyz;
  std::vector<float> normals;
  // Reserving avoids regrowth on big files; a point line takes at least 6
  // characters ("1 2 3\n"), so this never exceeds what the file can hold.
  const auto lines =
      std::min(static_cast<std::size_t>(std::count(bytes.begin(), bytes.end(), '\n')) + 1,
               bytes.size() / 6 + 1);
  xyz.reserve(3 * lines);

  int columns = 0;  // fixed by the first data line
  std::size_t first_data_line = 0;
  bool header_allowed = true;  // only before the first data line
  float values[8];
  for (;;) {
    cursor.SkipWhitespace();
    if (cursor.AtEnd()) break;
    const std::size_t line = cursor.line();
    if (*cursor.position() == '#') {
      cursor.SkipLine();
      continue;
    }
    int count = 0;
    if (!ParseLine(cursor, values, 8, count)) {
      if (header_allowed && count == 0) {  // column names
        header_allowed = false;
        cursor.SkipLine();
        continue;
      }
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     "line " + std::to_string(line) + ": '" + std::string(Excerpt(cursor.Token())) +
                         "' is not a number");
    }
    cursor.SkipLine();
    if (columns == 0) {
      if (count == 1 && header_allowed) {  // point count line
        header_allowed = false;
        continue;
      }
      if (!AllowedColumnCount(count, is_pts))
        ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "line " + std::to_string(line) + " has " + std::to_string(count) +
                           " numbers; expected 3 (x y z) or 6 (x y z nx ny nz)" +
                           (is_pts ? ", or 4/7 for .pts" : ""));
      columns = count;
      first_data_line = line;
      header_allowed = false;
      if (columns == 6) normals.reserve(3 * lines);
    } else if (count != columns) {
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     "line " + std::to_string(line) + " has " + std::to_string(count) +
                         " numbers, expected " + std::to_string(columns) + " as on line " +
                         std::to_string(first_data_line));
    }
    xyz.insert(xyz.end(), values, values + 3);
    if (columns == 6) normals.insert(normals.end(), values + 3, values + 6);
  }
  MeshData data;
  data.vertices = PointsFromInterleaved(xyz);
  if (!normals.empty()) data.normals = PointsFromInterleaved(normals);
  if (data.vertices.cols() == 0) ThrowFileError(ErrorCode::kInvalidArgument, path, "no vertices");
  return data;
}

}  // namespace r3pm::io
