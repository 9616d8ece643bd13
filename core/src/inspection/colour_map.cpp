#include "r3pm/inspection/colour_map.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm {

Rgb DeviationColour(double deviation, double limit) {
  if (!(limit > 0))
    throw Error(ErrorCode::kInvalidArgument,
                "DeviationColour: the limit must be positive, got " + std::to_string(limit));
  if (std::isnan(deviation)) return {128, 128, 128};
  const double t = std::clamp(deviation / limit, -1.0, 1.0);
  // The channels that fade towards the end colour: green and the far one.
  const auto fade = static_cast<uint8_t>(std::lround(255.0 * (1.0 - std::abs(t))));
  if (t < 0) return {fade, fade, 255};
  return {255, fade, fade};
}

}  // namespace r3pm
