#pragma once
// The colours of a deviation map, shared by the PLY export and the report
// picture: a diverging map, blue below the surface, white on it, red above,
// saturated at ±limit, so that a sign and a size read at a glance and a
// colour means the same in every file.

#include <cstdint>

namespace r3pm {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

// deviation / limit in [-1, 1] → blue … white … red; beyond ±1 the end colour.
// Linear in each half: t = deviation / limit gives (1 - |t|) x 255 in the two
// channels that fade, so -1 is (0, 0, 255), 0 is white and +1 is (255, 0, 0).
// NaN (no deviation) → mid grey (128, 128, 128). limit must be > 0 (throws
// kInvalidArgument otherwise).
Rgb DeviationColour(double deviation, double limit);

}  // namespace r3pm
