#pragma once
// Between the wire messages of r3pm.v1 and the core's types: request headers
// become RegistrationOptions (with every field checked), results become messages.

#include "r3pm/common/units.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/identification.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/v1/registration.pb.h"

namespace r3pm::server {

v1::LengthUnit ToProto(LengthUnit unit);
// LENGTH_UNIT_UNSPECIFIED maps to `fallback`; an unknown number throws INVALID_ARGUMENT.
LengthUnit FromProto(v1::LengthUnit unit, LengthUnit fallback);

// The unit the scan is in: the header's, else the CAD model's.
LengthUnit ScanUnit(const v1::ScanHeader& header, const CadModel& cad);

// The options a header asks for, the server's defaults where it leaves a field at 0.
// Throws r3pm::Error / RequestError (INVALID_ARGUMENT) naming the bad field.
// `defaults`: the server's own for what the header leaves unset (threads, the budget).
RegistrationOptions OptionsFromHeader(const v1::ScanHeader& header, const CadModel& cad,
                                      const RegistrationOptions& defaults);

// Writes everything a RegistrationResult carries (not request_id, model_version,
// scan_index, receive/queue/total times: the service knows those).
void FillResult(const RegistrationResult& result, LengthUnit scan_unit,
                v1::RegistrationResult* out);

// IdentifyPart's header: the candidates (checked: known, listed once), the
// shortlist and budget, and the options every candidate's registration uses.
// Throws like OptionsFromHeader; NOT_FOUND for an unknown candidate.
IdentificationOptions IdentificationFromHeader(const v1::ScanHeader& header,
                                               const CadLibrary& library,
                                               const RegistrationOptions& defaults);

void FillIdentification(const IdentificationResult& result, LengthUnit scan_unit,
                        v1::IdentificationResult* out);

}  // namespace r3pm::server
