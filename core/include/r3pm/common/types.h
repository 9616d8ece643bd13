#pragma once
// Geometry types shared by every stage. Points are columns (3 x N, float32):
// Kabsch, the network layers (W * X) and the affinity GEMM all read them that way.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>

namespace r3pm {

using Points = Eigen::Matrix3Xf;   // 3 x N, one point per column
using Normals = Eigen::Matrix3Xf;  // 3 x N unit normals, or empty
using Faces = Eigen::Matrix3Xi;    // 3 x F vertex indices, counter-clockwise seen from outside
using Rigid = Eigen::Isometry3d;   // transforms are kept in double; clouds are float

struct PointCloud {
  Points points;
  Normals normals;  // empty (0 columns) when the source has none
  Eigen::Index size() const { return points.cols(); }
  bool empty() const { return points.cols() == 0; }
  bool has_normals() const { return normals.cols() == points.cols() && normals.cols() > 0; }
};

struct TriangleMesh {
  Points vertices;
  Faces faces;
  bool empty() const { return faces.cols() == 0; }
};

// x -> s * x + t (uniform scale then translation). Normalization to the unit
// sphere is one of these; its inverse brings results back to caller units.
struct Similarity {
  float scale = 1.0f;
  Eigen::Vector3f translation = Eigen::Vector3f::Zero();

  Eigen::Vector3f Apply(const Eigen::Vector3f& x) const { return scale * x + translation; }
  Points Apply(const Points& x) const { return (scale * x).colwise() + translation; }
  Similarity Inverse() const { return {1.0f / scale, -translation / scale}; }
};

}  // namespace r3pm
