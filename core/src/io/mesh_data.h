#pragma once
// What every format reader produces: vertices, optional per-vertex normals and
// triangles (polygons already fan-triangulated). The public entry points turn
// it into a PointCloud or a validated TriangleMesh.

#include <filesystem>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm::io {

struct MeshData {
  Points vertices;
  Normals normals;             // 0 columns when the file has none
  std::vector<int> triangles;  // 3 indices per triangle
};

// Appends a polygon as a triangle fan (v0, vi, vi+1); polygons with fewer than
// three corners have no area and add nothing.
inline void AppendFan(const int* corners, std::size_t count, std::vector<int>& triangles) {
  for (std::size_t i = 1; i + 1 < count; ++i) {
    triangles.push_back(corners[0]);
    triangles.push_back(corners[i]);
    triangles.push_back(corners[i + 1]);
  }
}

// Throws kInvalidArgument if there are no vertices or a triangle index is out of range.
void CheckVerticesAndFaces(const std::filesystem::path& path, const MeshData& data);

PointCloud ToPointCloud(MeshData&& data);

// Throws kInvalidArgument if there are no faces or a vertex is not finite.
TriangleMesh ToTriangleMesh(const std::filesystem::path& path, MeshData&& data);

// Copies interleaved xyz values (3 per point) into a 3 x N matrix.
Points PointsFromInterleaved(const std::vector<float>& xyz);

}  // namespace r3pm::io
