#pragma once
// Length units of scans and CAD files. A scan in another unit than its CAD model
// is scaled on the way in; results go back in the scan's unit.

#include <string>

namespace r3pm {

enum class LengthUnit { kMillimetre, kCentimetre, kMetre, kInch };

// "mm", "cm", "m", "in"/"inch" (case-insensitive); throws r3pm::Error on anything else.
LengthUnit LengthUnitFromString(const std::string& text);
const char* ToString(LengthUnit unit);
// Metres per unit (1e-3 for mm).
double MetresPerUnit(LengthUnit unit);
// Factor that converts a length in `from` into `to`.
double UnitScale(LengthUnit from, LengthUnit to);

}  // namespace r3pm
