// A file reader (R3PM_FUZZ_READER, one target per format) on arbitrary bytes:
// it returns a mesh or throws r3pm::Error; anything else is a finding.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "r3pm/common/error.h"
#include "readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const r3pm::io::MeshData mesh = r3pm::io::R3PM_FUZZ_READER(
        "fuzz-input", std::string_view(reinterpret_cast<const char*>(data), size));
    (void)mesh;
  } catch (const r3pm::Error&) {
  }
  return 0;
}
