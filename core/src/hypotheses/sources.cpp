#include "r3pm/hypotheses/sources.h"

#include "r3pm/common/error.h"
#include "source_families.h"

namespace r3pm {

std::unique_ptr<PoseSource> MakePoseSource(HypothesisSource kind) {
  if (auto source = MakeLocalSource(kind)) return source;
  if (auto source = MakeGlobalSource(kind)) return source;
  throw Error(ErrorCode::kInvalidArgument, std::string("no pose source for ") + ToString(kind));
}

}  // namespace r3pm
