// Wavefront OBJ: "v x y z [w | r g b]" and "f a b c ..." whose corners may be
// "v", "v/vt", "v/vt/vn" or "v//vn", with negative indices counting back from
// the last vertex defined so far. Texture coordinates, normals (per corner,
// not per vertex), groups, materials, lines and points are ignored.

#include <charconv>
#include <vector>

#include "io_error.h"
#include "readers.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

class ObjParser {
 public:
  ObjParser(const std::filesystem::path& path, std::string_view bytes)
      : path_(path), cursor_(bytes) {
    xyz_.reserve(bytes.size() / 32 * 3);
  }

  MeshData Parse() {
    for (;;) {
      cursor_.SkipWhitespace();
      if (cursor_.AtEnd()) break;
      line_ = cursor_.line();
      const std::string_view keyword = cursor_.Token();
      if (keyword == "v") {
        ParseVertex();
      } else if (keyword == "f") {
        ParseFace();
      }
      cursor_.SkipLine();
    }
    MeshData data;
    data.vertices = PointsFromInterleaved(xyz_);
    data.triangles = std::move(triangles_);
    return data;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    ThrowFileError(ErrorCode::kInvalidArgument, path_,
                   "line " + std::to_string(line_) + ": " + what);
  }

  void ParseVertex() {
    for (int k = 0; k < 3; ++k) {
      cursor_.SkipBlanks();
      float value;
      if (!cursor_.Parse(value))
        Fail("vertex needs 3 coordinates, got '" + std::string(Excerpt(cursor_.Token())) + "'");
      xyz_.push_back(value);
    }
  }

  void ParseFace() {
    corners_.clear();
    const auto vertex_count = static_cast<long long>(xyz_.size() / 3);
    for (;;) {
      cursor_.SkipBlanks();
      if (cursor_.AtLineEnd()) break;
      const std::string_view corner = cursor_.Token();
      long long index = 0;
      const auto [next, ec] = std::from_chars(corner.data(), corner.data() + corner.size(), index);
      if (ec != std::errc() || (next != corner.data() + corner.size() && *next != '/'))
        Fail("bad face corner '" + std::string(Excerpt(corner)) + "'");
      if (index == 0) Fail("face index 0 (OBJ indices start at 1)");
      const long long resolved = index > 0 ? index - 1 : vertex_count + index;
      if (resolved < 0 || resolved >= vertex_count)
        Fail("face index " + std::to_string(index) + " out of range (" +
             std::to_string(vertex_count) + " vertices defined so far)");
      corners_.push_back(static_cast<int>(resolved));
    }
    AppendFan(corners_.data(), corners_.size(), triangles_);
  }

  const std::filesystem::path& path_;
  TextCursor cursor_;
  std::size_t line_ = 1;
  std::vector<float> xyz_;
  std::vector<int> triangles_;
  std::vector<int> corners_;
};

}  // namespace

MeshData ReadObjBytes(const std::filesystem::path& path, std::string_view bytes) {
  MeshData data = ObjParser(path, bytes).Parse();
  CheckVerticesAndFaces(path, data);
  return data;
}

}  // namespace r3pm::io
