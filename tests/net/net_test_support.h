#pragma once
// Shared fixtures for the network tests: small architectures (fast, tiny files)
// and smooth random shapes, all from fixed seeds.

#include <cmath>

#include "r3pm/common/random.h"
#include "r3pm/common/types.h"
#include "r3pm/net/architecture.h"

namespace r3pm::testing {

// Every structural feature of the paper's network at a fraction of its size.
inline Architecture SmallArchitecture() {
  Architecture a;
  a.variant = "test-small";
  a.phi_widths = {3, 16, 32};
  a.param_widths = {4, 8, 16};
  a.param_groups = {2, 4};
  a.param_head = {16, 8, 2};
  a.param_head_groups = {2};
  return a;
}

// SmallArchitecture with the context variant's local-context branch.
inline Architecture SmallContextArchitecture() {
  Architecture a = SmallArchitecture();
  a.variant = "test-small-context";
  a.local_widths = {kLocalPairInputs, 16, 24};
  a.local_neighbors = 8;
  a.local_radius = 0.3;
  return a;
}

// Small enough that flipping every byte of its file stays fast.
inline Architecture TinyArchitecture() {
  Architecture a;
  a.variant = "test-tiny";
  a.phi_widths = {3, 4, 8};
  a.param_widths = {4, 4, 8};
  a.param_groups = {2, 2};
  a.param_head = {8, 4, 2};
  a.param_head_groups = {2};
  return a;
}

inline Points RandomPoints(Eigen::Index n, uint64_t seed, double extent = 1.0) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (int d = 0; d < 3; ++d) p(d, j) = static_cast<float>(rng.Uniform(-extent, extent));
  return p;
}

// A smooth closed surface without symmetries: an ellipsoid with bumps of a few
// wavelengths (enough relief for point matching to get a grip), centred and
// inside the unit sphere (the network's normalized frame).
inline Points SmoothCloud(Eigen::Index n, uint64_t seed) {
  Rng rng(seed);
  Points p(3, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double z = rng.Uniform(-1.0, 1.0), phi = rng.Uniform(0.0, 6.283185307179586);
    const double s = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d dir(s * std::cos(phi), s * std::sin(phi), z);
    const double r = 1.0 + 0.3 * std::sin(5.0 * dir.x() + 1.0) * std::cos(4.0 * dir.y()) +
                     0.3 * std::sin(3.0 * dir.z() + 2.0 * dir.x());
    p.col(j) = (r * Eigen::Vector3d(0.8, 0.55, 0.4).cwiseProduct(dir)).cast<float>();
  }
  p.colwise() -= p.rowwise().mean();
  return p;
}

// The same points in another order (a "clean copy", as the paper's protocol).
inline Points Shuffled(const Points& points, uint64_t seed) {
  Rng rng(seed);
  Points out = points;
  for (Eigen::Index j = out.cols() - 1; j > 0; --j) out.col(j).swap(out.col(rng.UniformInt(0, j)));
  return out;
}

inline Eigen::Matrix3f Rotation(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized())
      .toRotationMatrix()
      .cast<float>();
}

inline double RotationErrorDegrees(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
  const double c = std::clamp(
      ((a.cast<double>() * b.cast<double>().transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace r3pm::testing
