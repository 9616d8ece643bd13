#pragma once
// The flags of a registration request (CAD id, unit, options), shared by the
// commands that send scans: register, stream and load.

#include <cstdint>
#include <string>
#include <vector>

#include "client/scan_upload.h"
#include "r3pm/v1/registration.pb.h"

namespace CLI {
class App;
}

namespace r3pm::client {

struct RequestFlags {
  std::string cad_id, unit, refine, coarse, request_id;
  int iterations = 0, points = 0;
  double tolerance = 0;
  uint64_t seed = 0;
  std::vector<double> initial_guess;
  int64_t chunk_points = kDefaultChunkPoints;
};

// --cad (required) --unit --iterations --points --tolerance --refine --coarse --seed
// --initial-guess --request-id --chunk-points
void AddRequestFlags(CLI::App& command, RequestFlags& flags);

v1::ScanHeader MakeHeader(const RequestFlags& flags, const std::string& request_id);

// The request id of scan `index` of `count`: the given id itself for a single scan,
// "<id>-<index>" otherwise (count 0: not known in advance).
std::string RequestIdFor(const RequestFlags& flags, size_t index, size_t count);

}  // namespace r3pm::client
