#pragma once
// Rigid 4x4 transforms (double) applied to float clouds, their inverses, and
// the 4x4 form of a similarity.

#include "r3pm/common/types.h"

namespace r3pm {

// R * p + t for every column of p.
inline Points TransformPoints(const Eigen::Matrix4d& t, const Points& p) {
  return (t.topLeftCorner<3, 3>().cast<float>() * p).colwise() +
         t.topRightCorner<3, 1>().cast<float>();
}

// The inverse of a rigid transform: [R^T, -R^T t].
inline Eigen::Vector3d TransformPoint(const Eigen::Matrix4d& t, const Eigen::Vector3d& p) {
  return t.topLeftCorner<3, 3>() * p + t.topRightCorner<3, 1>();
}

inline Eigen::Matrix4d InverseRigid(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
  inverse.topLeftCorner<3, 3>() = t.topLeftCorner<3, 3>().transpose();
  inverse.topRightCorner<3, 1>() = -inverse.topLeftCorner<3, 3>() * t.topRightCorner<3, 1>();
  return inverse;
}

// x -> scale * x + translation as a 4x4 matrix.
inline Eigen::Matrix4d SimilarityMatrix(const Similarity& sim) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= sim.scale;
  m.topRightCorner<3, 1>() = sim.translation.cast<double>();
  return m;
}

}  // namespace r3pm
