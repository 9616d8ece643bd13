#pragma once
// Distance from points to a CAD surface (docs/ARCHITECTURE.md §5, deviation):
// exact point-to-triangle distance through Embree's closest-point query on the
// mesh's BVH, signed by the angle-weighted pseudo-normal of the nearest feature
// (face, edge or vertex), so the sign is exact on closed meshes wherever the
// point is. A CAD model given as a point cloud has no faces: its distance is
// to the nearest of its points, unsigned. Built once per CAD model; immutable,
// safe to query from many threads.

#include <cstdint>
#include <memory>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

enum class SurfaceKind { kMesh, kPoints };
const char* ToString(SurfaceKind kind);  // "mesh" | "points"

struct SurfacePoint {
  // Signed for a mesh: positive outside (on the side the face normals point to),
  // negative inside; a cloud's distance is never negative.
  float distance = 0;
  Eigen::Vector3f closest = Eigen::Vector3f::Zero();
  int32_t face = -1;  // the nearest triangle (mesh) or point (cloud)
};

class SurfaceDistance {
 public:
  // Throws kInvalidArgument on an empty mesh, non-finite vertices or a face
  // index out of range. Degenerate (zero-area) triangles are kept: they still
  // have a nearest point. Vertices at the same position count as one for the
  // pseudo-normals, so a mesh with split vertices (unwelded STL, OBJ with
  // normals) is signed as its welded self.
  explicit SurfaceDistance(TriangleMesh mesh);
  // A CAD model given as a cloud. Throws kInvalidArgument when empty or non-finite.
  explicit SurfaceDistance(Points points);
  ~SurfaceDistance();
  SurfaceDistance(const SurfaceDistance&) = delete;
  SurfaceDistance& operator=(const SurfaceDistance&) = delete;

  SurfaceKind kind() const;
  // The nearest point of the surface to `query` (finite; throws kInvalidArgument otherwise).
  SurfacePoint Closest(const Eigen::Vector3f& query) const;
  // Closest(...).distance of every column, split over `threads` (throws like
  // Closest on a non-finite column).
  std::vector<float> Distances(const Points& queries, int threads = 1) const;

  // The mesh (empty for a cloud) and the cloud (empty for a mesh), for rendering.
  const TriangleMesh& mesh() const;
  const Points& points() const;
  // Total area of the mesh's triangles (0 for a cloud).
  double area() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace r3pm
