#pragma once
// Turning CAD meshes into clouds, and thinning clouds. All deterministic for a seed.

#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

// n points uniformly on the surface (triangle chosen by area, then a uniform
// barycentric point); normals are the face normals. Zero-area faces are never
// chosen. Throws kInvalidArgument on n <= 0, no faces, zero total area, a
// non-finite vertex or a face index out of range.
PointCloud SampleSurfaceUniform(const TriangleMesh& mesh, Eigen::Index n, uint64_t seed);

// n well-spread surface points: oversample uniformly (4n), then thin by
// farthest-point selection (an evenly spaced, Poisson-disk-like set). Costs
// O(n^2): ~20 ms for n = 2000; meant for CAD models, not whole scans.
PointCloud SampleSurfaceEven(const TriangleMesh& mesh, Eigen::Index n, uint64_t seed);

// Indices of n points chosen by farthest-point sampling, starting from a point
// picked by the seed, in selection order (any prefix is itself well spread).
// Returns all indices if n >= points.cols(). O(n * N). Throws on n <= 0 or a
// non-finite point.
std::vector<Eigen::Index> FarthestPointIndices(const Points& points, Eigen::Index n, uint64_t seed);

// n distinct indices of [0, count) drawn uniformly without replacement, in draw
// order. Throws when n < 0 or n > count.
std::vector<Eigen::Index> RandomIndices(Eigen::Index count, Eigen::Index n, uint64_t seed);

// min(count, points.cols()) columns spread evenly over `points` in their
// order (column i * cols / count): a subset of a raster-ordered depth frame,
// or of a subsample that keeps the scan's order, spans the whole scan.
// Throws kInvalidArgument on count <= 0.
Points EvenlySpacedColumns(const Points& points, Eigen::Index count);

// The cloud restricted to the given indices (normals kept when present).
// Throws on an index outside the cloud.
PointCloud Select(const PointCloud& cloud, const std::vector<Eigen::Index>& indices);

double SurfaceArea(const TriangleMesh& mesh);

}  // namespace r3pm
