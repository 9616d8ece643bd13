#pragma once
// Four small generated parts: enough for a few training steps in a test.

#include "r3pm/synth/shape_pool.h"

namespace r3pm::train {

inline ShapePool TinyPool() {
  ShapePoolSettings s;
  s.surface_points = 512;
  s.part_resolution = 24;
  ShapePool pool(s);
  pool.AddGeneratedParts(0, 4);
  return pool;
}

}  // namespace r3pm::train
