#pragma once
// Quadric-error edge collapse (Garland & Heckbert 1997) for marching-tetrahedra
// meshes, which spend many small triangles on flat faces. Collapses keep the mesh
// closed and edge-manifold (link condition), never fold a face over (normal check),
// and move the surface by about `max_error` at most, so flat faces and cylinders
// become a few large triangles while edges and small holes keep their shape.

#include <Eigen/Core>

#include "r3pm/common/types.h"
#include "r3pm/synth/sdf.h"

namespace r3pm {

struct SimplifyOptions {
  // mm; a collapse is allowed while the area-weighted squared distance of the new
  // vertex to the planes of the faces it replaces stays below max_error^2 per
  // average face. 0 keeps the mesh as it is.
  double max_error = 0.0;
  // Stop once the mesh is down to this many faces (0: only max_error limits).
  Eigen::Index target_faces = 0;
  // A collapse is refused if it turns any remaining face by more than acos of this.
  double min_normal_cosine = 0.3;
};

// Expects a closed, consistently oriented mesh (as MeshSolid makes) and returns one.
TriangleMesh SimplifyMesh(const TriangleMesh& mesh, const SimplifyOptions& options);

// MeshSolid, then SimplifyMesh with max_error = relative_error * the grid spacing
// (the surface then stays within a fraction of a cell of the unsimplified mesh).
TriangleMesh MeshSolidSimplified(const Solid& solid, int resolution, double relative_error);

}  // namespace r3pm
