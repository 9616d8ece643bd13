// A request header from arbitrary bytes: its options become RegistrationOptions
// (every field checked) for a small CAD model, or an error naming the field.

#include <cstddef>
#include <cstdint>

#include "r3pm/common/error.h"
#include "r3pm/pipeline/cad_library.h"
#include "server/proto_conversion.h"
#include "server/status_mapping.h"

namespace {

const r3pm::CadModel& Cube() {
  static const auto model = [] {
    r3pm::PointCloud surface;
    surface.points.resize(3, 512);
    for (int i = 0; i < 512; ++i) {  // points on three faces of a 40 mm cube
      const float u = static_cast<float>(i % 16) * 2.5f, v = static_cast<float>(i / 16 % 16) * 2.5f;
      surface.points.col(i) = i < 170   ? Eigen::Vector3f(u, v, 0)
                              : i < 340 ? Eigen::Vector3f(u, 0, v)
                                        : Eigen::Vector3f(0, u, v);
    }
    return r3pm::CadLibrary::BuildModel("cube", surface, 0, nullptr, r3pm::CadLibrarySettings{});
  }();
  return *model;
}

}  // namespace

// The CAD model is built before the first input: its load (shape signature,
// symmetries) under the sanitizers takes seconds, which libFuzzer would
// otherwise count as the first input's time and report as a timeout.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  Cube();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  r3pm::v1::ScanHeader header;
  if (!header.ParseFromArray(data, static_cast<int>(size))) return 0;
  try {
    const r3pm::RegistrationOptions options =
        r3pm::server::OptionsFromHeader(header, Cube(), r3pm::RegistrationOptions{});
    r3pm::ValidateOptions(options);
  } catch (const r3pm::server::RequestError&) {
  } catch (const r3pm::Error&) {
  }
  return 0;
}
