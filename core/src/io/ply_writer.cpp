// PLY output: float32 vertices (+ normals), faces as "list uchar int". Ascii
// values are written in their shortest round-trip form (std::to_chars), so an
// ascii file reads back bit-identical too.

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>

#include "file_bytes.h"
#include "io_error.h"
#include "r3pm/io/cloud_io.h"

namespace r3pm {
namespace {

std::string Header(PlyEncoding encoding, Eigen::Index vertices, bool normals, Eigen::Index faces) {
  std::string header = "ply\nformat ";
  header += encoding == PlyEncoding::kAscii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  header += "comment written by r3pm\n";
  header += "element vertex " + std::to_string(vertices) + "\n";
  header += "property float x\nproperty float y\nproperty float z\n";
  if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (faces >= 0) {
    header += "element face " + std::to_string(faces) + "\n";
    header += "property list uchar int vertex_indices\n";
  }
  header += "end_header\n";
  return header;
}

template <class T>
void AppendBinary(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

template <class T>
void AppendAscii(std::string& out, T value, char separator) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof(text), value);
  out.append(text, result.ptr);
  out.push_back(separator);
}

void AppendVertices(std::string& out, PlyEncoding encoding, const Points& points,
                    const Normals* normals) {
  const int per_vertex = normals ? 6 : 3;
  out.reserve(out.size() + static_cast<std::size_t>(points.cols()) * per_vertex *
                               (encoding == PlyEncoding::kAscii ? 14 : 4));
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    float values[6];
    for (int k = 0; k < 3; ++k) values[k] = points(k, i);
    if (normals)
      for (int k = 0; k < 3; ++k) values[3 + k] = (*normals)(k, i);
    for (int k = 0; k < per_vertex; ++k) {
      if (encoding == PlyEncoding::kAscii)
        AppendAscii(out, values[k], k + 1 == per_vertex ? '\n' : ' ');
      else
        AppendBinary(out, values[k]);
    }
  }
}

}  // namespace

void WritePly(const std::filesystem::path& path, const PointCloud& cloud, PlyEncoding encoding) {
  if (cloud.normals.cols() != 0 && cloud.normals.cols() != cloud.points.cols())
    io::ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "cannot write a cloud of " + std::to_string(cloud.points.cols()) +
                           " points with " + std::to_string(cloud.normals.cols()) + " normals");
  const bool normals = cloud.has_normals();
  std::string bytes = Header(encoding, cloud.points.cols(), normals, -1);
  AppendVertices(bytes, encoding, cloud.points, normals ? &cloud.normals : nullptr);
  io::WriteFileBytes(path, bytes);
}

void WritePly(const std::filesystem::path& path, const Points& points, const PlyPointExtras& extras,
              PlyEncoding encoding) {
  const auto n = static_cast<std::size_t>(points.cols());
  const bool scalar = !extras.scalar.empty(), colours = !extras.colours.empty();
  if (scalar && extras.scalar.size() != n)
    io::ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "cannot write " + std::to_string(n) + " points with " +
                           std::to_string(extras.scalar.size()) + " values of '" +
                           extras.scalar_name + "'");
  if (colours && extras.colours.size() != n)
    io::ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "cannot write " + std::to_string(n) + " points with " +
                           std::to_string(extras.colours.size()) + " colours");
  const bool name_ok =
      !extras.scalar_name.empty() &&
      std::all_of(extras.scalar_name.begin(), extras.scalar_name.end(),
                  [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
  if (scalar && !name_ok)
    io::ThrowFileError(
        ErrorCode::kInvalidArgument, path,
        "a PLY property needs a name of letters, digits and '_', not '" + extras.scalar_name + "'");
  std::string header = Header(encoding, points.cols(), false, -1);
  std::string more;
  if (scalar) more += "property float " + extras.scalar_name + "\n";
  if (colours) more += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header.insert(header.size() - std::string("end_header\n").size(), more);
  std::string bytes = std::move(header);
  bytes.reserve(bytes.size() + n * (encoding == PlyEncoding::kAscii ? 64 : 19));
  for (std::size_t i = 0; i < n; ++i) {
    const auto col = static_cast<Eigen::Index>(i);
    const bool ascii = encoding == PlyEncoding::kAscii;
    for (int k = 0; k < 3; ++k) {
      const bool last = k == 2 && !scalar && !colours;
      if (ascii)
        AppendAscii(bytes, points(k, col), last ? '\n' : ' ');
      else
        AppendBinary(bytes, points(k, col));
    }
    if (scalar) {
      if (ascii)
        AppendAscii(bytes, extras.scalar[i], colours ? ' ' : '\n');
      else
        AppendBinary(bytes, extras.scalar[i]);
    }
    if (colours) {
      for (int k = 0; k < 3; ++k) {
        if (ascii)
          AppendAscii(bytes, static_cast<int>(extras.colours[i][k]), k == 2 ? '\n' : ' ');
        else
          AppendBinary(bytes, extras.colours[i][k]);
      }
    }
  }
  io::WriteFileBytes(path, bytes);
}

void WritePly(const std::filesystem::path& path, const TriangleMesh& mesh, PlyEncoding encoding) {
  const Eigen::Index vertex_count = mesh.vertices.cols();
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces(k, f) < 0 || mesh.faces(k, f) >= vertex_count)
        io::ThrowFileError(ErrorCode::kInvalidArgument, path,
                           "cannot write mesh: face " + std::to_string(f) + " refers to vertex " +
                               std::to_string(mesh.faces(k, f)) + " of " +
                               std::to_string(vertex_count));
  std::string bytes = Header(encoding, vertex_count, false, mesh.faces.cols());
  AppendVertices(bytes, encoding, mesh.vertices, nullptr);
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    if (encoding == PlyEncoding::kAscii) {
      bytes += "3 ";
      for (int k = 0; k < 3; ++k) AppendAscii(bytes, mesh.faces(k, f), k == 2 ? '\n' : ' ');
    } else {
      AppendBinary(bytes, std::uint8_t{3});
      for (int k = 0; k < 3; ++k) AppendBinary(bytes, static_cast<std::int32_t>(mesh.faces(k, f)));
    }
  }
  io::WriteFileBytes(path, bytes);
}

}  // namespace r3pm
