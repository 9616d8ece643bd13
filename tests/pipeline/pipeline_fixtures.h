#pragma once
// A bundled-style CAD part and scans of it with known poses, generated in code.

#include <Eigen/Geometry>

#include "r3pm/geometry/sampling.h"
#include "r3pm/net/weights.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/synth/cad_parts.h"

namespace r3pm::testing {

inline const TriangleMesh& FlangeMesh() {
  static const TriangleMesh mesh = GenerateCranfieldPart(CranfieldPart::kFlange, 48);
  return mesh;
}

inline std::shared_ptr<const R3pmNet> SeededNet() {
  static const auto net = std::make_shared<const R3pmNet>(RandomWeights(PaperArchitecture(), 7));
  return net;
}

inline CadLibrarySettings SmallLibrarySettings() {
  CadLibrarySettings s;
  s.network_points = 256;
  s.fine_points = 2048;
  s.evaluation_points = 4096;
  return s;
}

// A rigid motion of `angle_deg` about a fixed oblique axis plus a translation.
inline Eigen::Matrix4d Motion(double angle_deg, const Eigen::Vector3d& translation) {
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(angle_deg * M_PI / 180.0, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  t.topRightCorner<3, 1>() = translation;
  return t;
}

inline Points Apply(const Eigen::Matrix4d& t, const Points& p) {
  return (t.topLeftCorner<3, 3>().cast<float>() * p).colwise() +
         t.topRightCorner<3, 1>().cast<float>();
}

inline Eigen::Matrix4d Inverse(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = t.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -inv.topLeftCorner<3, 3>() * t.topRightCorner<3, 1>();
  return inv;
}

}  // namespace r3pm::testing
