#pragma once
// A test part whose surface pins every rotation and translation: three unequal
// perpendicular plates meeting at the corner (2, 0, 0), z = 0 (area 2), y = 0
// (1.2) and x = 2 (0.6), sampled by area.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <random>

#include "r3pm/common/types.h"

namespace r3pm::testing {

// `n` points with min_x <= x < max_x (a partial view), each moved by a uniform
// jitter of spread `noise`.
inline Points CornerPlates(int n, uint64_t seed, float min_x = -1, float max_x = 3,
                           float noise = 0) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  const auto u = [&] { return static_cast<float>(rng()) / 4294967296.0f; };
  Points p(3, n);
  for (int i = 0; i < n;) {
    Eigen::Vector3f x;
    const float pick = u() * 3.8f;
    if (pick < 2.0f)
      x << 2 * u(), u(), 0;
    else if (pick < 3.2f)
      x << 2 * u(), 0, 0.6f * u();
    else
      x << 2, u(), 0.6f * u();
    if (x.x() < min_x || x.x() >= max_x) continue;
    x += noise * Eigen::Vector3f(u() - 0.5f, u() - 0.5f, u() - 0.5f);
    p.col(i++) = x;
  }
  return p;
}

}  // namespace r3pm::testing
