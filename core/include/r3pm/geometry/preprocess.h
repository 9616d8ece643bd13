#pragma once
// Stage 2 of the pipeline: clean, thin and normalize a cloud before matching.

#include <cstdint>

#include "r3pm/common/types.h"

namespace r3pm {

// Removes points with any NaN/Inf coordinate (and their normals), keeping the
// order of the rest. Returns how many were dropped. Throws when the cloud has
// normals but not one per point.
Eigen::Index DropNonFinite(PointCloud& cloud);

// One point per occupied voxel of edge `voxel` (the centroid of its points;
// normals averaged and renormalized). The grid starts at the cloud's minimum
// corner; output is ordered by voxel (x, then y, then z cell index), so it does
// not depend on the input order. Throws on voxel <= 0 or non-finite, on a
// non-finite point, and when the grid would need 2^31 or more cells per axis.
PointCloud VoxelDownsample(const PointCloud& cloud, float voxel);

enum class SubsampleMethod { kFarthest, kRandom };

// At most n points; the cloud unchanged if it already has n or fewer. kRandom
// keeps the chosen points in the cloud's order. Throws on n <= 0.
PointCloud Subsample(const PointCloud& cloud, Eigen::Index n, SubsampleMethod method,
                     uint64_t seed);

// The similarity that maps the CAD model into the unit sphere around its
// centroid: x' = s * (x - c) with s = 1 / max ||x - c||. Its Inverse() brings
// normalized results back to the caller's units. Throws on an empty or
// degenerate (all points equal) cloud.
Similarity UnitSphereNormalization(const Points& cad);

// Both throw on an empty cloud or a non-finite point.
Eigen::Vector3f Centroid(const Points& points);

// Length of the axis-aligned bounding-box diagonal.
float BoundingBoxDiagonal(const Points& points);

}  // namespace r3pm
