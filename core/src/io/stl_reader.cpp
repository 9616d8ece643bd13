// STL, ascii and binary. Binary is recognised by its size (84 + 50 n bytes for
// the n triangles it declares), not by the "solid" word: many binary
// exporters start their 80-byte header with "solid" too.

#include <string>
#include <vector>

#include "byte_order.h"
#include "io_error.h"
#include "readers.h"
#include "text_cursor.h"
#include "vertex_welder.h"

namespace r3pm::io {
namespace {

constexpr std::size_t kBinaryHeaderBytes = 84;  // 80-byte header + uint32 count
constexpr std::size_t kBinaryTriangleBytes = 50;

bool StartsWithSolid(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() &&
         (bytes[i] == ' ' || bytes[i] == '\t' || bytes[i] == '\r' || bytes[i] == '\n'))
    ++i;
  return bytes.substr(i, 5) == "solid";
}

MeshData Finish(const VertexWelder& welder, std::vector<int>&& triangles) {
  MeshData data;
  data.vertices = PointsFromInterleaved(welder.xyz());
  data.triangles = std::move(triangles);
  return data;
}

MeshData ReadBinaryStl(std::string_view bytes, std::uint32_t count) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + kBinaryHeaderBytes;
  VertexWelder welder(3 * std::size_t{count});
  std::vector<int> triangles;
  triangles.reserve(3 * std::size_t{count});
  for (std::uint32_t t = 0; t < count; ++t, p += kBinaryTriangleBytes) {
    // 12 bytes of facet normal (recomputable, ignored), 3 corners, 2 attribute bytes.
    for (int c = 0; c < 3; ++c) {
      const unsigned char* corner = p + 12 + 12 * c;
      triangles.push_back(welder.Add(LoadLittleEndian<float>(corner),
                                     LoadLittleEndian<float>(corner + 4),
                                     LoadLittleEndian<float>(corner + 8)));
    }
  }
  return Finish(welder, std::move(triangles));
}

MeshData ReadAsciiStl(const std::filesystem::path& path, std::string_view bytes) {
  TextCursor cursor(bytes);
  VertexWelder welder(bytes.size() / 40);
  std::vector<int> triangles;
  std::vector<int> facet;
  bool in_facet = false;
  for (;;) {
    cursor.SkipWhitespace();
    if (cursor.AtEnd()) break;
    const std::size_t line = cursor.line();
    const std::string_view word = cursor.Token();
    if (word == "facet") {
      facet.clear();
      in_facet = true;
    } else if (word == "normal") {
      for (int k = 0; k < 3; ++k) {  // the facet normal is recomputable: ignored
        cursor.SkipWhitespace();
        cursor.Token();
      }
    } else if (word == "vertex") {
      if (!in_facet)
        ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "line " + std::to_string(line) + ": vertex outside a facet");
      float v[3];
      for (float& value : v) {
        cursor.SkipBlanks();
        if (!cursor.Parse(value))
          ThrowFileError(
              ErrorCode::kInvalidArgument, path,
              "line " + std::to_string(line) + ": expected 3 coordinates after 'vertex'");
      }
      facet.push_back(welder.Add(v[0], v[1], v[2]));
    } else if (word == "endfacet") {
      if (facet.size() < 3)
        ThrowFileError(ErrorCode::kInvalidArgument, path,
                       "line " + std::to_string(line) + ": facet has " +
                           std::to_string(facet.size()) + " vertices, expected 3");
      AppendFan(facet.data(), facet.size(), triangles);
      in_facet = false;
    } else if (word == "solid" || word == "endsolid") {
      cursor.SkipLine();  // the solid's name may be anything
    } else if (word != "outer" && word != "loop" && word != "endloop") {
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     "line " + std::to_string(line) + ": unexpected '" +
                         std::string(Excerpt(word)) + "' in ascii STL");
    }
  }
  if (in_facet)
    ThrowFileError(ErrorCode::kDataLoss, path, "file ends inside a facet (truncated ascii STL)");
  return Finish(welder, std::move(triangles));
}

}  // namespace

MeshData ReadStlBytes(const std::filesystem::path& path, std::string_view bytes) {
  MeshData data;
  std::uint64_t expected = 0;
  std::uint32_t count = 0;
  if (bytes.size() >= kBinaryHeaderBytes) {
    count =
        LoadLittleEndian<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
    expected = kBinaryHeaderBytes + kBinaryTriangleBytes * std::uint64_t{count};
  }
  if (expected != 0 && bytes.size() == expected) {
    data = ReadBinaryStl(bytes, count);
  } else if (StartsWithSolid(bytes)) {
    data = ReadAsciiStl(path, bytes);
  } else if (bytes.size() < kBinaryHeaderBytes) {
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "not an ascii STL and too short for a binary one: expected at least 84 "
                   "bytes, got " +
                       std::to_string(bytes.size()));
  } else if (bytes.size() > expected) {
    data = ReadBinaryStl(bytes, count);  // some exporters pad the end
  } else {
    ThrowFileError(ErrorCode::kDataLoss, path,
                   "binary STL declares " + std::to_string(count) + " triangles, expected " +
                       std::to_string(expected) + " bytes, got " + std::to_string(bytes.size()));
  }
  CheckVerticesAndFaces(path, data);
  return data;
}

}  // namespace r3pm::io
