// PLY body: walks every element in header order. "vertex" and "face" are
// read; everything else (range_grid in the Stanford scans, tristrips, ...) is
// skipped value by value, which is the only correct way to step over list
// properties.

#include <algorithm>
#include <climits>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "io_error.h"
#include "ply_header.h"
#include "ply_sources.h"
#include "readers.h"

namespace r3pm::io {
namespace {

constexpr int kSkip = -1;

// Fewest bytes one record can take: lists may be empty, an ascii value is at
// least one character plus a separator.
std::uint64_t MinRecordBytes(const PlyElement& element, PlyFormat format) {
  std::uint64_t bytes = 0;
  for (const auto& property : element.properties) {
    if (format == PlyFormat::kAscii)
      bytes += 2;
    else
      bytes += PlyTypeSize(property.is_list ? property.count_type : property.type);
  }
  return bytes;
}

// Rejects counts the file cannot hold before anything is allocated for them.
void CheckDeclaredSizes(const std::filesystem::path& path, const PlyHeader& header,
                        std::uint64_t body_bytes) {
  const std::uint64_t budget = body_bytes + (header.format == PlyFormat::kAscii ? 1 : 0);
  std::uint64_t needed = 0;
  for (const auto& element : header.elements) {
    const std::uint64_t per_record = MinRecordBytes(element, header.format);
    if (per_record == 0) continue;
    if (element.count > (budget - needed) / per_record) {
      const std::string unit = header.format == PlyFormat::kAscii ? " characters" : " bytes";
      ThrowFileError(ErrorCode::kDataLoss, path,
                     "element '" + element.name + "' declares " + std::to_string(element.count) +
                         " records, which need at least " +
                         (element.count > std::numeric_limits<std::uint64_t>::max() / per_record
                              ? std::string("more than 2^64")
                              : std::to_string(needed + element.count * per_record)) +
                         unit + " of data, but the file has only " + std::to_string(body_bytes) +
                         unit + " after the header (truncated file or bad count)");
    }
    needed += element.count * per_record;
  }
}

int PropertyIndex(const PlyElement& element, std::string_view a, std::string_view b = {}) {
  for (std::size_t i = 0; i < element.properties.size(); ++i) {
    const auto& name = element.properties[i].name;
    if (name == a || (!b.empty() && name == b)) return static_cast<int>(i);
  }
  return kSkip;
}

template <class Source>
class PlyBodyReader {
 public:
  PlyBodyReader(const std::filesystem::path& path, Source& source, MeshData& out)
      : path_(path), source_(source), out_(out) {}

  void Read(const PlyElement& element) {
    if (element.properties.empty()) return;
    std::uint64_t record = 0;
    try {
      if (element.name == "vertex") {
        ReadVertices(element, record);
      } else if (element.name == "face") {
        ReadFaces(element, record);
      } else {
        for (; record < element.count; ++record) SkipRecord(element);
      }
    } catch (const Error& error) {
      ThrowFileError(error.code(), path_,
                     "element '" + element.name + "' record " + std::to_string(record) + " of " +
                         std::to_string(element.count) + ": " + error.what());
    }
  }

 private:
  void SkipValue(const PlyProperty& property) {
    if (!property.is_list) return source_.Skip(property.type);
    const std::int64_t count = ReadListCount(property);
    for (std::int64_t i = 0; i < count; ++i) source_.Skip(property.type);
  }
  void SkipRecord(const PlyElement& element) {
    for (const auto& property : element.properties) SkipValue(property);
  }
  std::int64_t ReadListCount(const PlyProperty& property) {
    const std::int64_t count = source_.ReadInteger(property.count_type);
    if (count < 0)
      throw Error(ErrorCode::kInvalidArgument,
                  "list '" + property.name + "' has negative length " + std::to_string(count));
    return count;
  }

  void ReadVertices(const PlyElement& element, std::uint64_t& record) {
    if (element.count > static_cast<std::uint64_t>(INT_MAX))
      throw Error(ErrorCode::kUnsupported, "more than 2^31 vertices");
    // Slot of each property: 0..2 position, 3..5 normal, kSkip otherwise.
    std::vector<int> slot(element.properties.size(), kSkip);
    const char* const axes[] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      const int index = PropertyIndex(element, axes[a]);
      if (index == kSkip || element.properties[index].is_list)
        throw Error(ErrorCode::kInvalidArgument,
                    std::string("vertex element has no scalar property '") + axes[a] + "'");
      slot[index] = a;
    }
    const int normal[] = {PropertyIndex(element, "nx", "normal_x"),
                          PropertyIndex(element, "ny", "normal_y"),
                          PropertyIndex(element, "nz", "normal_z")};
    bool has_normals = true;
    for (int index : normal)
      has_normals = has_normals && index != kSkip && !element.properties[index].is_list;
    if (has_normals)
      for (int a = 0; a < 3; ++a) slot[normal[a]] = 3 + a;

    const auto count = static_cast<Eigen::Index>(element.count);
    out_.vertices.resize(3, count);
    out_.normals.resize(3, has_normals ? count : 0);
    if constexpr (std::is_same_v<Source, PlyBinarySource>) {
      if (ReadFixedVertexRecords(element, slot, has_normals)) {
        record = element.count;
        have_vertices_ = true;
        return;
      }
    }
    float values[6] = {};
    for (; record < element.count; ++record) {
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (slot[p] == kSkip)
          SkipValue(property);
        else
          values[slot[p]] = source_.ReadFloat(property.type);
      }
      const auto i = static_cast<Eigen::Index>(record);
      out_.vertices.col(i) = Eigen::Vector3f(values[0], values[1], values[2]);
      if (has_normals) out_.normals.col(i) = Eigen::Vector3f(values[3], values[4], values[5]);
    }
    have_vertices_ = true;
  }

  // Binary records without lists all have the same size: one bounds check for
  // the whole element, then direct loads. False if the element has lists.
  bool ReadFixedVertexRecords(const PlyElement& element, const std::vector<int>& slot,
                              bool has_normals) {
    std::size_t record_bytes = 0;
    std::size_t offset[6] = {};
    PlyType type[6] = {};
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& property = element.properties[p];
      if (property.is_list) return false;
      if (slot[p] != kSkip) {
        offset[slot[p]] = record_bytes;
        type[slot[p]] = property.type;
      }
      record_bytes += PlyTypeSize(property.type);
    }
    const unsigned char* records = source_.Take(record_bytes * element.count);
    const bool swap = source_.swap();
    const int slots = has_normals ? 6 : 3;
    float values[6] = {};
    for (std::uint64_t r = 0; r < element.count; ++r) {
      const unsigned char* record = records + r * record_bytes;
      for (int s = 0; s < slots; ++s) values[s] = LoadPlyValue(record + offset[s], type[s], swap);
      const auto i = static_cast<Eigen::Index>(r);
      out_.vertices.col(i) = Eigen::Vector3f(values[0], values[1], values[2]);
      if (has_normals) out_.normals.col(i) = Eigen::Vector3f(values[3], values[4], values[5]);
    }
    return true;
  }

  void ReadFaces(const PlyElement& element, std::uint64_t& record) {
    const int list = PropertyIndex(element, "vertex_indices", "vertex_index");
    if (list == kSkip || !element.properties[list].is_list)
      throw Error(ErrorCode::kUnsupported, "face element has no 'vertex_indices' list");
    const std::int64_t limit = have_vertices_ ? out_.vertices.cols() : INT_MAX;
    // Only as many triangles as the bytes left could encode (an empty list is one byte).
    const PlyProperty& indices = element.properties[list];
    const std::size_t triangle_bytes =
        source_.is_ascii() ? 8 : PlyTypeSize(indices.count_type) + 3 * PlyTypeSize(indices.type);
    out_.triangles.reserve(
        out_.triangles.size() +
        3 * std::min<std::uint64_t>(element.count, source_.remaining() / triangle_bytes));
    std::vector<int> corners;
    for (; record < element.count; ++record) {
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (static_cast<int>(p) != list) {
          SkipValue(property);
          continue;
        }
        const std::int64_t count = ReadListCount(property);
        corners.clear();
        for (std::int64_t k = 0; k < count; ++k) {
          const std::int64_t index = source_.ReadInteger(property.type);
          if (index < 0 || index >= limit)
            throw Error(ErrorCode::kInvalidArgument,
                        "vertex index " + std::to_string(index) + " out of range (" +
                            std::to_string(out_.vertices.cols()) + " vertices)");
          corners.push_back(static_cast<int>(index));
        }
        AppendFan(corners.data(), corners.size(), out_.triangles);
      }
    }
  }

  const std::filesystem::path& path_;
  Source& source_;
  MeshData& out_;
  bool have_vertices_ = false;
};

template <class Source>
MeshData ReadBody(const std::filesystem::path& path, const PlyHeader& header, Source& source) {
  MeshData data;
  PlyBodyReader<Source> reader(path, source, data);
  for (const auto& element : header.elements) reader.Read(element);
  return data;
}

}  // namespace

MeshData ReadPlyBytes(const std::filesystem::path& path, std::string_view bytes) {
  const PlyHeader header = ParsePlyHeader(path, bytes);
  const std::string_view body = bytes.substr(header.body_offset);
  CheckDeclaredSizes(path, header, body.size());
  MeshData data;
  if (header.format == PlyFormat::kAscii) {
    PlyAsciiSource source(body, header.body_line);
    data = ReadBody(path, header, source);
  } else {
    PlyBinarySource source(body, header.format == PlyFormat::kBinaryBigEndian);
    data = ReadBody(path, header, source);
  }
  if (data.vertices.cols() == 0) {
    bool declared = false;
    for (const auto& element : header.elements) declared = declared || element.name == "vertex";
    if (!declared) ThrowFileError(ErrorCode::kInvalidArgument, path, "PLY has no vertex element");
  }
  CheckVerticesAndFaces(path, data);
  return data;
}

}  // namespace r3pm::io
