// Entry points: pick the reader by extension, then shape the result as a
// cloud (non-finite points kept, for the caller to count) or a mesh (validated).

#include "r3pm/io/cloud_io.h"

#include <string>

#include "file_bytes.h"
#include "file_format.h"
#include "io_error.h"
#include "ply_header.h"
#include "readers.h"

namespace r3pm {
namespace {

io::FileFormat RequireFormat(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    io::ThrowFileError(ErrorCode::kNotFound, path, "file not found");
  const auto format = io::FormatFromExtension(path);
  if (!format)
    io::ThrowFileError(ErrorCode::kUnsupported, path,
                       "unknown extension '" + path.extension().string() +
                           "' (supported: " + io::SupportedExtensions() + ")");
  return *format;
}

io::MeshData ReadAny(const std::filesystem::path& path, io::FileFormat format) {
  const io::FileBytes bytes = io::ReadFileBytes(path);
  switch (format) {
    case io::FileFormat::kPly:
      return io::ReadPlyBytes(path, bytes);
    case io::FileFormat::kPcd:
      return io::ReadPcdBytes(path, bytes);
    case io::FileFormat::kTextCloud:
      return io::ReadTextCloudBytes(path, bytes);
    case io::FileFormat::kStl:
      return io::ReadStlBytes(path, bytes);
    case io::FileFormat::kObj:
      return io::ReadObjBytes(path, bytes);
    case io::FileFormat::kOff:
      return io::ReadOffBytes(path, bytes);
  }
  return {};
}

}  // namespace

PointCloud ReadPointCloud(const std::filesystem::path& path) {
  return io::ToPointCloud(ReadAny(path, RequireFormat(path)));
}

TriangleMesh ReadMesh(const std::filesystem::path& path) {
  const io::FileFormat format = RequireFormat(path);
  if (format != io::FileFormat::kPly && !io::IsMeshFormat(format))
    io::ThrowFileError(ErrorCode::kUnsupported, path,
                       "'" + path.extension().string() +
                           "' holds a point cloud, not a mesh (mesh formats: .stl .obj .off .ply)");
  return io::ToTriangleMesh(path, ReadAny(path, format));
}

bool HasFaces(const std::filesystem::path& path) {
  const io::FileFormat format = RequireFormat(path);
  if (io::IsMeshFormat(format)) return true;
  if (format != io::FileFormat::kPly) return false;
  // Headers are small; read the whole file only if the first 64 KiB hold no end_header.
  const std::string prefix = io::ReadFilePrefix(path, 1 << 16);
  const io::PlyHeader header = io::FindPlyHeaderEnd(prefix) != std::string::npos
                                   ? io::ParsePlyHeader(path, prefix)
                                   : io::ParsePlyHeader(path, io::ReadFileBytes(path).view());
  for (const auto& element : header.elements)
    if (element.name == "face" && element.count > 0) return true;
  return false;
}

}  // namespace r3pm
