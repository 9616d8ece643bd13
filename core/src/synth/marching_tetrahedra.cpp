#include "r3pm/synth/marching_tetrahedra.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

// A cube corner as bits (x = 1, y = 2, z = 4) relative to the cube's lowest sample.
using Tetrahedron = std::array<int, 4>;

Eigen::Vector3i CornerOffset(int corner) {
  return {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
}

// Kuhn triangulation: one tetrahedron per axis order a, b, c, on the monotone path
// 0 -> a -> a + b -> 7. Odd orders are mirrored, so two vertices are swapped to keep
// every tetrahedron positively oriented (the case table below assumes it).
std::array<Tetrahedron, 6> KuhnTetrahedra() {
  constexpr std::array<std::array<int, 3>, 6> kOrders = {
      {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}}};
  std::array<Tetrahedron, 6> tets{};
  for (size_t i = 0; i < kOrders.size(); ++i) {
    const int a = 1 << kOrders[i][0];
    const int ab = a | (1 << kOrders[i][1]);
    Tetrahedron tet = {0, a, ab, 7};
    Eigen::Matrix3d edges;
    for (int k = 0; k < 3; ++k) edges.col(k) = CornerOffset(tet[k + 1]).cast<double>();
    if (edges.determinant() < 0.0) std::swap(tet[1], tet[2]);
    tets[i] = tet;
  }
  return tets;
}

// Triangles of one positively oriented tetrahedron per inside mask (bit i: vertex i
// inside), as pairs of tetrahedron vertices whose edge holds the triangle's vertex.
// Built from the single-vertex case (the triangle parallel to the opposite face,
// wound like it, i.e. away from the inside vertex) and the two-vertex quad, carried to
// every other case by an even permutation, which keeps the orientation.
struct TriangleEdges {
  std::array<std::array<int, 2>, 3> edge;
};
struct CaseTable {
  std::array<std::vector<TriangleEdges>, 16> triangles;
};

CaseTable BuildCaseTable() {
  std::vector<std::array<int, 4>> even;
  std::array<int, 4> perm = {0, 1, 2, 3};
  do {
    int inversions = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) inversions += perm[i] > perm[j];
    if (inversions % 2 == 0) even.push_back(perm);
  } while (std::next_permutation(perm.begin(), perm.end()));

  CaseTable table;
  for (int mask = 1; mask < 15; ++mask) {
    const int inside = __builtin_popcount(static_cast<unsigned>(mask));
    for (const auto& p : even) {
      auto in = [&](int k) { return (mask >> p[k]) & 1; };
      if (inside == 1 && in(0)) {
        table.triangles[mask].push_back({{{{p[0], p[1]}, {p[0], p[2]}, {p[0], p[3]}}}});
      } else if (inside == 3 && !in(0)) {
        table.triangles[mask].push_back({{{{p[0], p[3]}, {p[0], p[2]}, {p[0], p[1]}}}});
      } else if (inside == 2 && in(0) && in(1)) {
        const std::array<int, 2> q0 = {p[0], p[2]}, q1 = {p[0], p[3]}, q2 = {p[1], p[3]},
                                 q3 = {p[1], p[2]};
        table.triangles[mask].push_back({{q0, q1, q2}});
        table.triangles[mask].push_back({{q0, q2, q3}});
      } else {
        continue;
      }
      break;
    }
  }
  return table;
}

}  // namespace

TriangleMesh MarchTetrahedra(const SdfGrid& grid) {
  const Eigen::Vector3i& n = grid.size;
  if (n.minCoeff() < 2 || grid.values.size() != static_cast<size_t>(int64_t{n.x()} * n.y() * n.z()))
    throw Error(ErrorCode::kInvalidArgument,
                "MarchTetrahedra: grid of " + std::to_string(grid.values.size()) +
                    " values does not match its size " + std::to_string(n.x()) + " x " +
                    std::to_string(n.y()) + " x " + std::to_string(n.z()));
  const std::array<Tetrahedron, 6> tets = KuhnTetrahedra();
  const CaseTable table = BuildCaseTable();
  std::array<int64_t, 8> corner_step{};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3i o = CornerOffset(c);
    corner_step[c] = o.x() + int64_t{n.x()} * (o.y() + int64_t{n.y()} * o.z());
  }

  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  // One vertex per grid edge with a sign change. Every Kuhn edge runs from a lower
  // sample (the corner whose bits are a subset of the other's) in one of 7 directions;
  // cubes of layer z only touch edges starting in sample layers z and z + 1, so two
  // rolling layers of edge -> vertex ids replace a hash map.
  const size_t layer_size = static_cast<size_t>(n.x()) * n.y() * 8;
  std::array<std::vector<int>, 2> vertex_of_edge = {std::vector<int>(layer_size, -1),
                                                    std::vector<int>(layer_size, -1)};
  auto edge_vertex = [&](const Eigen::Vector3i& cube, int ca, int cb,
                         const std::array<float, 8>& f) {
    if ((ca & cb) != ca) std::swap(ca, cb);
    const Eigen::Vector3i lower = cube + CornerOffset(ca);
    int& id =
        vertex_of_edge[lower.z() & 1]
                      [(static_cast<size_t>(lower.x()) + static_cast<size_t>(n.x()) * lower.y()) *
                           8 +
                       static_cast<size_t>(ca ^ cb)];
    if (id < 0) {
      id = static_cast<int>(vertices.size());
      const double t = f[ca] / (static_cast<double>(f[ca]) - f[cb]);
      const Eigen::Vector3d lo = grid.origin + grid.spacing * lower.cast<double>();
      const Eigen::Vector3d hi =
          grid.origin + grid.spacing * (cube + CornerOffset(cb)).cast<double>();
      vertices.push_back((lo + t * (hi - lo)).cast<float>());
    }
    return id;
  };

  for (int z = 0; z + 1 < n.z(); ++z) {
    std::fill(vertex_of_edge[(z + 1) & 1].begin(), vertex_of_edge[(z + 1) & 1].end(), -1);
    for (int y = 0; y + 1 < n.y(); ++y)
      for (int x = 0; x + 1 < n.x(); ++x) {
        const int64_t base = x + int64_t{n.x()} * (y + int64_t{n.y()} * z);
        std::array<float, 8> f;
        int inside_corners = 0;
        for (int c = 0; c < 8; ++c) {
          f[c] = grid.values[static_cast<size_t>(base + corner_step[c])];
          inside_corners += f[c] < 0.0f;
        }
        if (inside_corners == 0 || inside_corners == 8) continue;
        const Eigen::Vector3i cube(x, y, z);
        for (const Tetrahedron& tet : tets) {
          int mask = 0;
          for (int k = 0; k < 4; ++k) mask |= (f[tet[k]] < 0.0f ? 1 : 0) << k;
          for (const TriangleEdges& tri : table.triangles[mask]) {
            Eigen::Vector3i face;
            for (int k = 0; k < 3; ++k)
              face[k] = edge_vertex(cube, tet[tri.edge[k][0]], tet[tri.edge[k][1]], f);
            faces.push_back(face);
          }
        }
      }
  }

  TriangleMesh mesh;
  mesh.vertices.resize(3, static_cast<Eigen::Index>(vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i)
    mesh.vertices.col(static_cast<Eigen::Index>(i)) = vertices[i];
  mesh.faces.resize(3, static_cast<Eigen::Index>(faces.size()));
  for (size_t i = 0; i < faces.size(); ++i) mesh.faces.col(static_cast<Eigen::Index>(i)) = faces[i];
  return mesh;
}

TriangleMesh MeshSolid(const Solid& solid, int resolution) {
  if (resolution < 4 || resolution > 1024)
    throw Error(ErrorCode::kInvalidArgument,
                "MeshSolid: resolution must lie in [4, 1024], got " + std::to_string(resolution));
  if (solid.bounds.isEmpty() || !solid.bounds.sizes().allFinite() ||
      !(solid.bounds.sizes().maxCoeff() > 0.0))
    throw Error(ErrorCode::kInvalidArgument, "MeshSolid: the solid's bounds are empty or infinite");
  const double spacing = solid.bounds.sizes().maxCoeff() / resolution;
  return WeldVertices(MarchTetrahedra(SampleSdf(solid, spacing)));
}

}  // namespace r3pm
