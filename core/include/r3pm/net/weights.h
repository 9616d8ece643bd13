#pragma once
// The weights file (.r3w): versioned, self-describing, checksummed. Layout and
// field meanings are documented in models/README.md.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "r3pm/net/architecture.h"

namespace r3pm {

struct Tensor {
  std::vector<int64_t> shape;
  std::vector<float> values;  // row-major
};

struct Weights {
  Architecture architecture;
  std::string model_version;         // free text set by the trainer, e.g. "r3pm-paper-2026.12"
  std::string metadata_json = "{}";  // training provenance; opaque to the runtime
  std::map<std::string, Tensor> tensors;
  std::string checksum;  // "sha256:<hex>" of the file body; filled by Load/Save
};

// Throws r3pm::Error naming the file and what is wrong: missing (kNotFound), bad
// magic, truncated, checksum mismatch (kDataLoss), unsupported format version or
// architecture (kUnsupported, naming the field), a header tensor that is missing,
// extra or shaped differently from Architecture::Tensors() (naming the tensor and
// both shapes), or a non-finite value. The checks are listed in models/README.md.
Weights LoadWeights(const std::filesystem::path& path);
// The same checks on a file's bytes already in memory; `source` names them in errors.
Weights ParseWeights(const std::string& bytes, const std::string& source);
void SaveWeights(const std::filesystem::path& path, Weights& weights);  // sets weights.checksum

// Checks names and shapes against the architecture's Tensors(); throws naming the first mismatch.
void ValidateWeights(const Weights& weights);

// Deterministic He-style initialisation from a seed: for tests and as the
// starting point of training.
Weights RandomWeights(const Architecture& architecture, uint64_t seed);

}  // namespace r3pm
