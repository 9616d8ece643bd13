#pragma once
// The one Embree device of the process and its error checks, shared by the
// inspection's Embree users (surface_distance.cpp, ray_caster.cpp): a second
// device would start a second task system and duplicate the error plumbing.
// Internal to r3pm_inspection, the only library that sees Embree headers.

#include <embree3/rtcore.h>

namespace r3pm::embree {

// Created on first use; throws kInternal when Embree cannot create it.
RTCDevice Device();

// Forgets an earlier failure on this thread, before a sequence of calls that
// CheckError follows.
void ClearError(RTCDevice device);

// Throws when the last Embree call on this thread failed, naming the step:
// kInvalidArgument for Embree's invalid argument, kInternal otherwise.
void CheckError(RTCDevice device, const char* step);

}  // namespace r3pm::embree
