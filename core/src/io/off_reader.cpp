// Geomview OFF: a keyword ending in "OFF" ("OFF", "NOFF" with per-vertex
// normals, "COFF" with colours, "STOFF", ...), then "nv nf ne", then one vertex
// per line and one "n i0 ... i(n-1) [colour]" face per line. '#' starts a comment.

#include <algorithm>
#include <vector>

#include "io_error.h"
#include "readers.h"
#include "text_cursor.h"

namespace r3pm::io {
namespace {

class OffParser {
 public:
  OffParser(const std::filesystem::path& path, std::string_view bytes)
      : path_(path), bytes_(bytes), cursor_(bytes) {}

  MeshData Parse() {
    NextData();
    const std::string_view keyword = cursor_.Token();
    if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF")
      Fail(ErrorCode::kInvalidArgument, "not an OFF file (first word is not OFF)");
    const std::string_view variant = keyword.substr(0, keyword.size() - 3);
    if (variant.find_first_of("4n") != std::string_view::npos)
      Fail(ErrorCode::kUnsupported, "'" + std::string(keyword) + "' (only 3D OFF is read)");
    const bool has_normals = variant.find('N') != std::string_view::npos;

    const long long vertex_count = Count("vertex count");
    const long long face_count = Count("face count");
    cursor_.SkipLine();  // the edge count, if any, is not needed
    // A vertex line takes at least 6 characters, a face line at least 2.
    const std::size_t rest =
        bytes_.size() - static_cast<std::size_t>(cursor_.position() - bytes_.data());
    if (static_cast<unsigned long long>(vertex_count) > rest / 6 ||
        static_cast<unsigned long long>(face_count) > rest / 2)
      Fail(ErrorCode::kDataLoss, "header declares " + std::to_string(vertex_count) +
                                     " vertices and " + std::to_string(face_count) +
                                     " faces, more than the " + std::to_string(rest) +
                                     " remaining bytes can hold (truncated file or bad counts)");

    MeshData data;
    data.vertices.resize(3, vertex_count);
    data.normals.resize(3, has_normals ? vertex_count : 0);
    for (long long i = 0; i < vertex_count; ++i) {
      NextData("vertex " + std::to_string(i) + " of " + std::to_string(vertex_count));
      float values[6];
      for (int k = 0; k < (has_normals ? 6 : 3); ++k) values[k] = Number<float>("coordinate");
      data.vertices.col(i) = Eigen::Vector3f(values[0], values[1], values[2]);
      if (has_normals) data.normals.col(i) = Eigen::Vector3f(values[3], values[4], values[5]);
      cursor_.SkipLine();
    }
    // A triangle line takes at least 8 characters ("3 0 1 2\n").
    data.triangles.reserve(3 * std::min(static_cast<std::size_t>(face_count), rest / 8));
    std::vector<int> corners;
    for (long long f = 0; f < face_count; ++f) {
      NextData("face " + std::to_string(f) + " of " + std::to_string(face_count));
      const long long n = Number<long long>("corner count");
      if (n < 0) Fail(ErrorCode::kInvalidArgument, line() + "negative corner count");
      corners.clear();
      for (long long k = 0; k < n; ++k) {
        const long long index = Number<long long>("vertex index");
        if (index < 0 || index >= vertex_count)
          Fail(ErrorCode::kInvalidArgument, line() + "face index " + std::to_string(index) +
                                                " out of range (" + std::to_string(vertex_count) +
                                                " vertices)");
        corners.push_back(static_cast<int>(index));
      }
      AppendFan(corners.data(), corners.size(), data.triangles);
      cursor_.SkipLine();
    }
    return data;
  }

 private:
  [[noreturn]] void Fail(ErrorCode code, const std::string& what) const {
    ThrowFileError(code, path_, what);
  }
  std::string line() const { return "line " + std::to_string(cursor_.line()) + ": "; }

  // Moves to the next token that is not in a comment; throws kDataLoss at the end.
  void NextData(const std::string& expected = "the OFF keyword") {
    for (;;) {
      cursor_.SkipWhitespace();
      if (cursor_.AtEnd())
        Fail(ErrorCode::kDataLoss, "file ends before " + expected + " (truncated)");
      if (*cursor_.position() != '#') return;
      cursor_.SkipLine();
    }
  }

  template <class T>
  T Number(const char* what) {
    cursor_.SkipBlanks();
    if (cursor_.AtLineEnd())
      Fail(ErrorCode::kInvalidArgument, line() + "missing " + std::string(what));
    T value;
    if (!cursor_.Parse(value))
      Fail(ErrorCode::kInvalidArgument,
           line() + "expected " + what + ", got '" + std::string(Excerpt(cursor_.Token())) + "'");
    return value;
  }

  long long Count(const char* what) {
    cursor_.SkipBlanks();
    if (cursor_.AtLineEnd()) NextData(what);  // counts may follow "OFF" on the next line
    const long long value = Number<long long>(what);
    if (value < 0) Fail(ErrorCode::kInvalidArgument, line() + "negative " + what);
    return value;
  }

  const std::filesystem::path& path_;
  std::string_view bytes_;
  TextCursor cursor_;
};

}  // namespace

MeshData ReadOffBytes(const std::filesystem::path& path, std::string_view bytes) {
  MeshData data = OffParser(path, bytes).Parse();
  CheckVerticesAndFaces(path, data);
  return data;
}

}  // namespace r3pm::io
