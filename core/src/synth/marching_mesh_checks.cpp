#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/synth/marching_tetrahedra.h"

namespace r3pm {
TriangleMesh WeldVertices(const TriangleMesh& mesh) {
  const Eigen::Index n = mesh.vertices.cols();
  if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= n))
    throw Error(ErrorCode::kInvalidArgument,
                "WeldVertices: a face refers to a vertex outside [0, " + std::to_string(n) + ")");
  if (!mesh.vertices.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "WeldVertices: a vertex is not finite");
  // Sorting the vertices brings equal positions together in O(V log V) (cheaper than
  // hashing every face corner); each run of equal positions maps to its first vertex.
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < static_cast<int>(n); ++i) order[static_cast<size_t>(i)] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const auto pa = mesh.vertices.col(a);
    const auto pb = mesh.vertices.col(b);
    if (pa.x() != pb.x()) return pa.x() < pb.x();
    if (pa.y() != pb.y()) return pa.y() < pb.y();
    if (pa.z() != pb.z()) return pa.z() < pb.z();
    return a < b;
  });
  std::vector<int> representative(static_cast<size_t>(n));
  for (size_t i = 0; i < order.size(); ++i) {
    const bool same = i > 0 && mesh.vertices.col(order[i]) == mesh.vertices.col(order[i - 1]);
    representative[static_cast<size_t>(order[i])] =
        same ? representative[static_cast<size_t>(order[i - 1])] : order[i];
  }

  std::vector<int> new_index(static_cast<size_t>(n), -1);
  std::vector<int> kept_vertices;
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(static_cast<size_t>(mesh.faces.cols()));
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    Eigen::Vector3i face;
    for (int k = 0; k < 3; ++k) face[k] = representative[static_cast<size_t>(mesh.faces(k, f))];
    if (face[0] == face[1] || face[1] == face[2] || face[2] == face[0]) continue;
    for (int k = 0; k < 3; ++k) {
      int& index = new_index[static_cast<size_t>(face[k])];
      if (index < 0) {
        index = static_cast<int>(kept_vertices.size());
        kept_vertices.push_back(face[k]);
      }
      face[k] = index;
    }
    faces.push_back(face);
  }
  TriangleMesh welded;
  welded.vertices.resize(3, static_cast<Eigen::Index>(kept_vertices.size()));
  for (size_t i = 0; i < kept_vertices.size(); ++i)
    welded.vertices.col(static_cast<Eigen::Index>(i)) = mesh.vertices.col(kept_vertices[i]);
  welded.faces.resize(3, static_cast<Eigen::Index>(faces.size()));
  for (size_t i = 0; i < faces.size(); ++i)
    welded.faces.col(static_cast<Eigen::Index>(i)) = faces[i];
  return welded;
}

bool IsClosedAndOriented(const TriangleMesh& mesh) {
  if (mesh.faces.cols() == 0) return false;
  const Eigen::Index n = mesh.vertices.cols();
  std::vector<uint64_t> directed;
  directed.reserve(static_cast<size_t>(3 * mesh.faces.cols()));
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.faces(k, f);
      const int b = mesh.faces((k + 1) % 3, f);
      if (a < 0 || b < 0 || a >= n || b >= n || a == b) return false;
      directed.push_back(static_cast<uint64_t>(a) << 32 | static_cast<uint32_t>(b));
    }
  std::sort(directed.begin(), directed.end());
  if (std::adjacent_find(directed.begin(), directed.end()) != directed.end()) return false;
  for (const uint64_t e : directed) {
    const uint64_t reverse = (e << 32) | (e >> 32);
    if (!std::binary_search(directed.begin(), directed.end(), reverse)) return false;
  }
  return true;
}

double SignedVolume(const TriangleMesh& mesh) {
  const Eigen::Index n = mesh.vertices.cols();
  if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= n))
    throw Error(ErrorCode::kInvalidArgument,
                "SignedVolume: a face refers to a vertex outside [0, " + std::to_string(n) + ")");
  double six_volume = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)).cast<double>();
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f)).cast<double>();
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f)).cast<double>();
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

}  // namespace r3pm
