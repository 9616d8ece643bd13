#include <string>

#include "r3pm/common/error.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm {

const char* ToString(FineMethod method) {
  switch (method) {
    case FineMethod::kNone:
      return "none";
    case FineMethod::kGicp:
      return "gicp";
    case FineMethod::kIcp:
      return "icp";
  }
  return "unknown";
}

FineMethod FineMethodFromString(const std::string& text) {
  if (text == "gicp") return FineMethod::kGicp;
  if (text == "icp") return FineMethod::kIcp;
  if (text == "none") return FineMethod::kNone;
  throw Error(ErrorCode::kInvalidArgument,
              "fine method: unknown value '" + text + "' (expected gicp, icp or none)");
}

}  // namespace r3pm
