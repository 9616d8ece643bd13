#include "r3pm/net/architecture.h"

#include <sstream>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

std::string Join(const std::vector<int>& values) {
  std::ostringstream out;
  out << '[';
  for (size_t i = 0; i < values.size(); ++i) out << (i ? "," : "") << values[i];
  out << ']';
  return out.str();
}

std::vector<int64_t> Shape(std::initializer_list<int> dims) {
  std::vector<int64_t> shape;
  for (int d : dims) shape.push_back(d);
  return shape;
}

// Linear weight [out, in] then bias [out], torch's naming and layout.
void AddLinear(std::vector<TensorSpec>& specs, const std::string& prefix, int in, int out) {
  specs.push_back({prefix + ".weight", Shape({out, in})});
  specs.push_back({prefix + ".bias", Shape({out})});
}

void AddNorm(std::vector<TensorSpec>& specs, const std::string& prefix, int channels) {
  specs.push_back({prefix + ".weight", Shape({channels})});
  specs.push_back({prefix + ".bias", Shape({channels})});
}

[[noreturn]] void Unsupported(const std::string& field, const std::string& why) {
  throw Error(ErrorCode::kUnsupported, "network architecture field '" + field + "' " + why);
}

void CheckWidths(const std::string& field, const std::vector<int>& widths, int input) {
  if (widths.size() < 2) Unsupported(field, "needs at least two widths, got " + Join(widths));
  if (widths.front() != input)
    Unsupported(field, "must start with " + std::to_string(input) + ", got " + Join(widths));
  for (int w : widths)
    if (w < 1 || w > kMaxLayerWidth)
      Unsupported(field,
                  "has a width outside 1.." + std::to_string(kMaxLayerWidth) + ": " + Join(widths));
}

void CheckGroups(const std::string& field, const std::vector<int>& groups,
                 const std::vector<int>& channels) {
  if (groups.size() != channels.size())
    Unsupported(field,
                "needs " + std::to_string(channels.size()) + " entries, got " + Join(groups));
  for (size_t i = 0; i < groups.size(); ++i)
    if (groups[i] < 1 || channels[i] % groups[i] != 0)
      Unsupported(field, "entry " + std::to_string(i) + " (" + std::to_string(groups[i]) +
                             ") does not divide " + std::to_string(channels[i]) + " channels");
}

}  // namespace

const char* ToString(GlobalFeatureMode mode) {
  switch (mode) {
    case GlobalFeatureMode::kNone:
      return "none";
    case GlobalFeatureMode::kAdd:
      return "add";
  }
  return "unknown";
}

GlobalFeatureMode GlobalFeatureModeFromString(const std::string& text) {
  if (text == "none") return GlobalFeatureMode::kNone;
  if (text == "add") return GlobalFeatureMode::kAdd;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown global_feature mode '" + text + "' (expected \"none\" or \"add\")");
}

int64_t TensorSpec::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::vector<TensorSpec> Architecture::Tensors() const {
  std::vector<TensorSpec> specs;
  for (size_t i = 0; i + 1 < phi_widths.size(); ++i)
    AddLinear(specs, "phi." + std::to_string(i), phi_widths[i], phi_widths[i + 1]);
  for (size_t i = 0; i + 1 < param_widths.size(); ++i) {
    AddLinear(specs, "param.conv." + std::to_string(i), param_widths[i], param_widths[i + 1]);
    AddNorm(specs, "param.norm." + std::to_string(i), param_widths[i + 1]);
  }
  for (size_t i = 0; i + 1 < param_head.size(); ++i) {
    AddLinear(specs, "param.head." + std::to_string(i), param_head[i], param_head[i + 1]);
    if (i + 2 < param_head.size())  // the last head layer is a plain Linear
      AddNorm(specs, "param.head_norm." + std::to_string(i), param_head[i + 1]);
  }
  for (size_t i = 0; i + 1 < local_widths.size(); ++i)
    AddLinear(specs, "local." + std::to_string(i), local_widths[i], local_widths[i + 1]);
  return specs;
}

std::string Architecture::Difference(const Architecture& other) const {
  auto differ = [](const std::string& field, const std::string& a, const std::string& b) {
    return field + ": " + a + " vs " + b;
  };
  if (variant != other.variant) return differ("variant", variant, other.variant);
  if (phi_widths != other.phi_widths)
    return differ("phi_widths", Join(phi_widths), Join(other.phi_widths));
  if (global_feature != other.global_feature)
    return differ("global_feature", ToString(global_feature), ToString(other.global_feature));
  if (param_widths != other.param_widths)
    return differ("param_widths", Join(param_widths), Join(other.param_widths));
  if (param_groups != other.param_groups)
    return differ("param_groups", Join(param_groups), Join(other.param_groups));
  if (param_head != other.param_head)
    return differ("param_head", Join(param_head), Join(other.param_head));
  if (param_head_groups != other.param_head_groups)
    return differ("param_head_groups", Join(param_head_groups), Join(other.param_head_groups));
  if (sinkhorn_iterations != other.sinkhorn_iterations)
    return differ("sinkhorn_iterations", std::to_string(sinkhorn_iterations),
                  std::to_string(other.sinkhorn_iterations));
  if (local_widths != other.local_widths)
    return differ("local_widths", Join(local_widths), Join(other.local_widths));
  if (has_local_context() && local_neighbors != other.local_neighbors)
    return differ("local_neighbors", std::to_string(local_neighbors),
                  std::to_string(other.local_neighbors));
  if (has_local_context() && local_radius != other.local_radius)
    return differ("local_radius", std::to_string(local_radius), std::to_string(other.local_radius));
  return "";
}

Architecture PaperArchitecture() {
  return Architecture{};
}

Architecture ContextArchitecture() {
  Architecture a;
  a.variant = "context";
  a.phi_widths = {3, 64, 64, 64};
  a.local_widths = {kLocalPairInputs, 64, 64, 128};
  a.local_neighbors = 16;
  a.local_radius = 0.2;
  // ParamNet predicts two scalars; a quarter of the paper's width costs a third
  // of the compute per iteration.
  a.param_widths = {4, 64, 64, 128, 256};
  a.param_groups = {8, 8, 8, 16};
  a.param_head = {256, 128, 64, 2};
  a.param_head_groups = {8, 8};
  return a;
}

Architecture ArchitectureForVariant(const std::string& variant) {
  if (variant == "paper") return PaperArchitecture();
  if (variant == "context") return ContextArchitecture();
  throw Error(ErrorCode::kInvalidArgument,
              "unknown network variant '" + variant + "' (expected \"paper\" or \"context\")");
}

void ValidateArchitecture(const Architecture& arch) {
  if (arch.variant.empty()) Unsupported("variant", "is empty");
  CheckWidths("phi_widths", arch.phi_widths, 3);
  CheckWidths("param_widths", arch.param_widths, 4);
  CheckGroups("param_groups", arch.param_groups,
              std::vector<int>(arch.param_widths.begin() + 1, arch.param_widths.end()));
  CheckWidths("param_head", arch.param_head, arch.param_widths.back());
  if (arch.param_head.back() != 2)
    Unsupported("param_head",
                "must end with 2 outputs (beta, alpha), got " + Join(arch.param_head));
  CheckGroups("param_head_groups", arch.param_head_groups,
              std::vector<int>(arch.param_head.begin() + 1, arch.param_head.end() - 1));
  if (arch.has_local_context()) {
    CheckWidths("local_widths", arch.local_widths, kLocalPairInputs);
    if (arch.local_neighbors < 1 || arch.local_neighbors > kMaxLocalNeighbors)
      Unsupported("local_neighbors", "must be in 1.." + std::to_string(kMaxLocalNeighbors) +
                                         ", got " + std::to_string(arch.local_neighbors));
    if (!(arch.local_radius > 0.0 && arch.local_radius <= 2.0))
      Unsupported("local_radius", "must be in (0, 2] (unit-sphere units), got " +
                                      std::to_string(arch.local_radius));
  }
  if (arch.sinkhorn_iterations < 1 || arch.sinkhorn_iterations > kMaxSinkhornIterations)
    Unsupported("sinkhorn_iterations", "must be in 1.." + std::to_string(kMaxSinkhornIterations) +
                                           ", got " + std::to_string(arch.sinkhorn_iterations));
}

}  // namespace r3pm
