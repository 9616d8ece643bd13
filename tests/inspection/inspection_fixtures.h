#pragma once
// Meshes with known insides and a brute-force reference for the inspection
// tests: every triangle tried, in double, with nothing shared with the code
// under test.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "r3pm/common/types.h"
#include "support/box_mesh.h"

namespace r3pm::testing {

inline TriangleMesh Tetrahedron() {
  TriangleMesh mesh;
  mesh.vertices.resize(3, 4);
  mesh.vertices << 0, 10, 0, 0,  //
      0, 0, 10, 0,               //
      0, 0, 0, 10;
  mesh.faces.resize(3, 4);
  mesh.faces << 0, 0, 0, 1,  //
      2, 1, 3, 2,            //
      1, 3, 2, 3;
  return mesh;
}

inline Eigen::Vector3d Corner(const TriangleMesh& mesh, Eigen::Index face, int k) {
  return mesh.vertices.col(mesh.faces(k, face)).cast<double>();
}

inline Eigen::Vector3d ClosestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double t = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

// The plane's foot when it lies inside the triangle (all three edge tests on
// the normal's side), else the nearest of the three edges.
inline double BruteTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  if (n.squaredNorm() > 0) {
    const Eigen::Vector3d foot = p - (p - a).dot(n) / n.squaredNorm() * n;
    if ((b - a).cross(foot - a).dot(n) >= 0 && (c - b).cross(foot - b).dot(n) >= 0 &&
        (a - c).cross(foot - c).dot(n) >= 0)
      return (p - foot).norm();
  }
  return std::min({(p - ClosestOnSegment(p, a, b)).norm(), (p - ClosestOnSegment(p, b, c)).norm(),
                   (p - ClosestOnSegment(p, c, a)).norm()});
}

inline double BruteDistance(const TriangleMesh& mesh, const Eigen::Vector3f& query) {
  const Eigen::Vector3d p = query.cast<double>();
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    best = std::min(
        best, BruteTriangleDistance(p, Corner(mesh, f, 0), Corner(mesh, f, 1), Corner(mesh, f, 2)));
  return best;
}

// Generalized winding number (solid angles, Van Oosterom & Strackee): 1 inside a
// closed outward-wound mesh, 0 outside.
inline double WindingNumber(const TriangleMesh& mesh, const Eigen::Vector3f& query) {
  const Eigen::Vector3d p = query.cast<double>();
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = Corner(mesh, f, 0) - p, b = Corner(mesh, f, 1) - p,
                          c = Corner(mesh, f, 2) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    total += 2 * std::atan2(numerator, denominator);
  }
  return total / (4 * std::numbers::pi);
}

inline double Diagonal(const Points& points) {
  return (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
}

}  // namespace r3pm::testing
