#include "mesh_data.h"

#include <cmath>
#include <sstream>
#include <string>

#include "io_error.h"

namespace r3pm::io {

void CheckVerticesAndFaces(const std::filesystem::path& path, const MeshData& data) {
  if (data.vertices.cols() == 0) ThrowFileError(ErrorCode::kInvalidArgument, path, "no vertices");
  const auto vertex_count = data.vertices.cols();
  for (std::size_t i = 0; i < data.triangles.size(); ++i) {
    const int index = data.triangles[i];
    if (index < 0 || index >= vertex_count)
      ThrowFileError(ErrorCode::kInvalidArgument, path,
                     "triangle " + std::to_string(i / 3) + " refers to vertex " +
                         std::to_string(index) + " but there are " + std::to_string(vertex_count) +
                         " vertices (face index out of range)");
  }
}

PointCloud ToPointCloud(MeshData&& data) {
  PointCloud cloud;
  cloud.points = std::move(data.vertices);
  cloud.normals = std::move(data.normals);
  return cloud;
}

TriangleMesh ToTriangleMesh(const std::filesystem::path& path, MeshData&& data) {
  if (data.triangles.empty()) ThrowFileError(ErrorCode::kInvalidArgument, path, "has no faces");
  for (Eigen::Index i = 0; i < data.vertices.cols(); ++i) {
    if (!data.vertices.col(i).allFinite()) {
      std::ostringstream what;
      what << "vertex " << i << " is not finite (" << data.vertices(0, i) << ", "
           << data.vertices(1, i) << ", " << data.vertices(2, i) << ")";
      ThrowFileError(ErrorCode::kInvalidArgument, path, what.str());
    }
  }
  TriangleMesh mesh;
  mesh.vertices = std::move(data.vertices);
  mesh.faces = Eigen::Map<const Faces>(data.triangles.data(), 3,
                                       static_cast<Eigen::Index>(data.triangles.size() / 3));
  return mesh;
}

Points PointsFromInterleaved(const std::vector<float>& xyz) {
  return Eigen::Map<const Points>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
}

}  // namespace r3pm::io
