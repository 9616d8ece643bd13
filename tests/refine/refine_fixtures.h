#pragma once
// Test inputs for fine registration, generated in code: an asymmetric union of
// boxes (no symmetry, so the true pose is the only minimum) and perturbations.

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <utility>

#include "r3pm/common/types.h"

namespace r3pm::testing {

// Appends an axis-aligned box (12 triangles, outward-facing) to `mesh`.
inline void AppendBox(TriangleMesh& mesh, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  const Eigen::Index base = mesh.vertices.cols();
  mesh.vertices.conservativeResize(3, base + 8);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.col(base + i) =
        Eigen::Vector3f(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int quads[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  const Eigen::Vector3f centre = 0.5f * (lo + hi);
  for (const auto& q : quads) {
    for (const auto& tri : {Eigen::Vector3i(q[0], q[1], q[2]), Eigen::Vector3i(q[0], q[2], q[3])}) {
      Eigen::Vector3i face = tri.array() + static_cast<int>(base);
      const Eigen::Vector3f a = mesh.vertices.col(face[0]);
      const Eigen::Vector3f n =
          (mesh.vertices.col(face[1]) - a).cross(mesh.vertices.col(face[2]) - a);
      if (n.dot(a - centre) < 0.0f) std::swap(face[1], face[2]);
      mesh.faces.conservativeResize(3, mesh.faces.cols() + 1);
      mesh.faces.col(mesh.faces.cols() - 1) = face;
    }
  }
}

// A bracket-like part about the size of the unit sphere: a plate, a tower and a rib.
inline TriangleMesh AsymmetricPart() {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 0);
  mesh.faces.resize(3, 0);
  AppendBox(mesh, {-0.8f, -0.5f, -0.1f}, {0.8f, 0.5f, 0.1f});
  AppendBox(mesh, {0.3f, -0.4f, 0.1f}, {0.7f, 0.0f, 0.6f});
  AppendBox(mesh, {-0.7f, 0.2f, 0.1f}, {-0.2f, 0.45f, 0.3f});
  return mesh;
}

inline Eigen::Matrix4f Pose(double angle_deg, const Eigen::Vector3d& axis,
                            const Eigen::Vector3d& translation) {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  pose.topRightCorner<3, 1>() = translation;
  return pose.cast<float>();
}

inline Points Transform(const Eigen::Matrix4f& pose, const Points& points) {
  return (pose.topLeftCorner<3, 3>() * points).colwise() + pose.topRightCorner<3, 1>();
}

inline double RotationErrorDeg(const Eigen::Matrix4f& expected, const Eigen::Matrix4f& actual) {
  const Eigen::Matrix3d r = expected.topLeftCorner<3, 3>().cast<double>().transpose() *
                            actual.topLeftCorner<3, 3>().cast<double>();
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

inline double TranslationError(const Eigen::Matrix4f& expected, const Eigen::Matrix4f& actual) {
  return (expected.topRightCorner<3, 1>() - actual.topRightCorner<3, 1>()).cast<double>().norm();
}

}  // namespace r3pm::testing
