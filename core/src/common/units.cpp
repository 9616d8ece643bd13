#include "r3pm/common/units.h"

#include <algorithm>
#include <cctype>

#include "r3pm/common/error.h"

namespace r3pm {

LengthUnit LengthUnitFromString(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "mm" || t == "millimetre" || t == "millimeter") return LengthUnit::kMillimetre;
  if (t == "cm" || t == "centimetre" || t == "centimeter") return LengthUnit::kCentimetre;
  if (t == "m" || t == "metre" || t == "meter") return LengthUnit::kMetre;
  if (t == "in" || t == "inch") return LengthUnit::kInch;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown length unit '" + text + "' (expected mm, cm, m or inch)");
}

const char* ToString(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return "mm";
    case LengthUnit::kCentimetre:
      return "cm";
    case LengthUnit::kMetre:
      return "m";
    case LengthUnit::kInch:
      return "inch";
  }
  return "?";
}

double MetresPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return 1e-3;
    case LengthUnit::kCentimetre:
      return 1e-2;
    case LengthUnit::kMetre:
      return 1.0;
    case LengthUnit::kInch:
      return 0.0254;
  }
  return 1.0;
}

double UnitScale(LengthUnit from, LengthUnit to) {
  return MetresPerUnit(from) / MetresPerUnit(to);
}

}  // namespace r3pm
