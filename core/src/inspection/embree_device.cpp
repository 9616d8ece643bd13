#include "embree_device.h"

#include <string>

#include "r3pm/common/error.h"

namespace r3pm::embree {
namespace {

const char* ErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "unknown error";
}

// Embree keeps its error code per thread; the callback adds its text, so both
// are read on the thread that made the call that failed.
thread_local std::string message;

void RecordError(void*, RTCError, const char* text) {
  message = text ? text : "";
}

}  // namespace

// One device for the process: creating one costs milliseconds and starts
// Embree's task system. "threads=1": a BVH is built on the thread that builds
// its CAD model, as every other part of the model (CadLibrary::LoadDirectory
// spreads models over its threads), not on a pool sized to the machine.
RTCDevice Device() {
  static const RTCDevice device = [] {
    RTCDevice d = rtcNewDevice("threads=1");
    if (d == nullptr)
      throw Error(ErrorCode::kInternal, std::string("Embree: cannot create a device (") +
                                            ErrorName(rtcGetDeviceError(nullptr)) + ")");
    rtcSetDeviceErrorFunction(d, RecordError, nullptr);
    return d;
  }();
  return device;
}

void ClearError(RTCDevice device) {
  rtcGetDeviceError(device);
  message.clear();
}

void CheckError(RTCDevice device, const char* step) {
  const RTCError code = rtcGetDeviceError(device);
  if (code == RTC_ERROR_NONE) return;
  const ErrorCode ours =
      code == RTC_ERROR_INVALID_ARGUMENT ? ErrorCode::kInvalidArgument : ErrorCode::kInternal;
  std::string text = std::string("Embree: ") + step + " failed: " + ErrorName(code);
  if (!message.empty()) text += " (" + message + ")";
  message.clear();
  throw Error(ours, text);
}

}  // namespace r3pm::embree
