#pragma once
// An axis-aligned box of 12 triangles, outward-facing: the simulators' and the
// inspection's test part.

#include "r3pm/common/types.h"

namespace r3pm::testing {

inline TriangleMesh BoxMesh(const Eigen::Vector3f& centre, const Eigen::Vector3f& size) {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.col(i) =
        centre +
        0.5f * Eigen::Vector3f(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1).cwiseProduct(size);
  const int quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  mesh.faces.resize(3, 12);
  for (int q = 0; q < 6; ++q) {
    mesh.faces.col(2 * q) = Eigen::Vector3i(quads[q][0], quads[q][1], quads[q][2]);
    mesh.faces.col(2 * q + 1) = Eigen::Vector3i(quads[q][0], quads[q][2], quads[q][3]);
  }
  return mesh;
}

// The box with corners lo and hi.
inline TriangleMesh BoxSpanning(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  return BoxMesh(0.5f * (lo + hi), hi - lo);
}

}  // namespace r3pm::testing
