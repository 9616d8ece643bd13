#pragma once
// Parameter checks shared by the SDF builders.

#include <cmath>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm::sdf_checks {

inline void RequirePositive(double value, const std::string& what) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw Error(ErrorCode::kInvalidArgument,
                what + " must be a positive finite length, got " + std::to_string(value));
}

}  // namespace r3pm::sdf_checks
