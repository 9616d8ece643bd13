#pragma once
// Rays against a CAD model through Embree's BVH: the first surface a ray meets,
// how far along it, which primitive and the surface's normal there. The
// inspection picture (core/cli/report) shades its views with one orthographic
// ray per sample, so that no hand-written rasteriser draws the part. A mesh is
// cast as its triangles; a CAD model given as a cloud as a sphere around each
// point. Built once; immutable, safe to cast from many threads.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/inspection/surface_distance.h"

namespace r3pm {

struct RayHit {
  float t = 0;             // distance from the origin (the direction counts as unit length)
  int32_t primitive = -1;  // the triangle (mesh) or point (cloud) that was hit
  // Unit, geometric: a triangle's face normal by its winding (pointing to where
  // its corners turn counter-clockwise), a sphere's outward normal. Never
  // flipped toward the ray: a face met from behind has normal.dot(direction) > 0.
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
};

class RayCaster {
 public:
  // Throws kInvalidArgument on an empty mesh, a non-finite vertex or a face
  // index out of range. Zero-area triangles are kept; a ray never hits them.
  explicit RayCaster(const TriangleMesh& mesh);
  // A sphere of `radius` around every point. Throws kInvalidArgument when there
  // are no points, one is not finite or the radius is not finite and > 0;
  // kUnsupported when this Embree was built without point geometry.
  RayCaster(const Points& points, float radius);
  ~RayCaster();
  RayCaster(RayCaster&&) noexcept;
  RayCaster& operator=(RayCaster&&) noexcept;
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  SurfaceKind kind() const;

  // The nearest hit with t in [0, t_max], none when the ray misses. The
  // direction need not be unit. Throws kInvalidArgument when the origin or the
  // direction is not finite, the direction is zero or t_max is NaN or < 0.
  std::optional<RayHit> Cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                             float t_max = std::numeric_limits<float>::infinity()) const;
  // Cast(origins.col(i), directions.col(i), t_max) for every column, split over
  // `threads`. Throws kInvalidArgument when the counts differ, else like Cast.
  std::vector<std::optional<RayHit>> CastAll(
      const Points& origins, const Points& directions, int threads = 1,
      float t_max = std::numeric_limits<float>::infinity()) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace r3pm
