#pragma once
// Meshing a solid: sample its SDF on a regular grid, then marching tetrahedra. Each
// grid cube is split into the six tetrahedra around its main diagonal (Kuhn
// triangulation, identical in every cube, so neighbouring cubes agree on the face
// diagonals). A tetrahedron has no ambiguous cases, so the result is a closed,
// edge-manifold surface: each edge-crossing vertex is shared through a per-edge key,
// and triangles are wound counter-clockwise seen from outside (normals point from
// negative to positive SDF).

#include <Eigen/Core>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/synth/sdf.h"

namespace r3pm {

struct SdfGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // position of sample (0, 0, 0)
  double spacing = 1.0;                              // mm between samples
  Eigen::Vector3i size = Eigen::Vector3i::Zero();    // samples along x, y, z
  std::vector<float> values;                         // x fastest, then y, then z
  float at(int x, int y, int z) const {
    return values[static_cast<size_t>(x) +
                  static_cast<size_t>(size.x()) * (y + static_cast<size_t>(size.y()) * z)];
  }
};

// Samples the solid with the given spacing over its bounds plus a margin of two
// samples, so every sample on the grid's border is outside and the surface closes.
// Blocks of the grid whose centre is provably far from the surface (|f| /
// kSdfLipschitzBound beyond the block's reach) are filled from the centre value
// without evaluating each sample. Values within 1e-3 spacing of zero are pushed to
// +1e-3 spacing so that no surface vertex lands exactly on a sample (no zero-area
// triangles, no vertices shared by unrelated edges). Throws on a non-finite SDF value
// or a grid above 2^28 samples.
SdfGrid SampleSdf(const Solid& solid, double spacing);

TriangleMesh MarchTetrahedra(const SdfGrid& grid);

// Merges vertices with identical coordinates and drops faces that then repeat a
// vertex. Vertex order follows first use in the faces; unused vertices are dropped.
TriangleMesh WeldVertices(const TriangleMesh& mesh);

// Sample, march and weld, with `resolution` grid cells along the longest side of the
// solid's bounds (4 to 1024).
TriangleMesh MeshSolid(const Solid& solid, int resolution);

// What the mesher guarantees, as checks (tests, and the random-part generator's guard):
// every directed edge occurs once and its reverse once, i.e. each edge is shared by
// exactly two faces that traverse it in opposite directions.
bool IsClosedAndOriented(const TriangleMesh& mesh);
// Volume enclosed by a closed mesh: positive when faces are wound outward.
double SignedVolume(const TriangleMesh& mesh);

}  // namespace r3pm
