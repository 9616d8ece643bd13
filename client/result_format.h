#pragma once
// How the client prints answers: proto3's canonical JSON (field names as in the
// .proto, every field present) for machines, a short summary for people.

#include <google/protobuf/message.h>

#include <string>

#include "r3pm/v1/registration.pb.h"

namespace r3pm::client {

// One line of JSON.
std::string ToJson(const google::protobuf::Message& message);

std::string FormatResult(const v1::RegistrationResult& result);
std::string FormatCadModels(const v1::ListCadModelsResponse& models);
std::string FormatServerInfo(const v1::ServerInfo& info);

}  // namespace r3pm::client
