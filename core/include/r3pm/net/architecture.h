#pragma once
// The one definition of the R3PM-Net architecture (paper Sec. 3, ARCHITECTURE §4):
// layer names, shapes and order. The Eigen runtime, the weights file and the
// libtorch trainer all read it from here, so a weights file means the same to each.

#include <cstdint>
#include <string>
#include <vector>

namespace r3pm {

// How phi's max-pooled global vector enters each point's descriptor; the paper
// leaves it open. kNone: the per-point features alone. kAdd: per-point + pooled.
enum class GlobalFeatureMode { kNone, kAdd };
const char* ToString(GlobalFeatureMode mode);
GlobalFeatureMode GlobalFeatureModeFromString(const std::string& text);  // throws on unknown

struct TensorSpec {
  std::string name;            // e.g. "phi.0.weight"
  std::vector<int64_t> shape;  // row-major, torch convention: Linear weight is [out, in]
  int64_t numel() const;
};

struct Architecture {
  std::string variant = "paper";
  // phi: per-point MLP widths, input 3 (raw normalized xyz) to D. ReLU after every layer.
  std::vector<int> phi_widths = {3, 64, 64, 64, 128, 1024};
  GlobalFeatureMode global_feature = GlobalFeatureMode::kNone;
  // ParamNet: per-point MLP on [xyz, 0|1] with GroupNorm + ReLU, max-pool, then a head.
  std::vector<int> param_widths = {4, 64, 64, 64, 128, 1024};
  std::vector<int> param_groups = {8, 8, 8, 8, 16};   // GroupNorm groups per per-point layer
  std::vector<int> param_head = {1024, 512, 256, 2};  // last layer -> (beta, alpha) pre-softplus
  std::vector<int> param_head_groups = {16, 16};      // GroupNorm groups for hidden head layers
  int sinkhorn_iterations = 5;
  // Local geometric context (the "context" variant; empty in the paper's): a
  // PointNet over each point's neighbourhood of rotation-invariant pair features
  // (net/local_context.h), max-pooled over the neighbours and appended to phi's
  // descriptor. Widths start at kLocalPairInputs; ReLU after every layer.
  std::vector<int> local_widths;
  int local_neighbors = 16;   // neighbours sampled per point
  double local_radius = 0.2;  // neighbourhood radius, unit-sphere units

  bool has_local_context() const { return !local_widths.empty(); }
  int phi_dim() const { return phi_widths.back(); }
  int local_dim() const { return has_local_context() ? local_widths.back() : 0; }
  int feature_dim() const { return phi_dim() + local_dim(); }
  // Every tensor in file order, e.g. phi.0.weight [64,3], phi.0.bias [64], ...,
  // param.conv.0.weight, param.conv.0.bias, param.norm.0.weight, param.norm.0.bias, ...
  std::vector<TensorSpec> Tensors() const;
  // Describes the first field in which two architectures differ, or "" if equal.
  std::string Difference(const Architecture& other) const;
};

// The paper's network: phi without the pooled vector in the descriptor.
Architecture PaperArchitecture();
// The paper's network plus local geometric context, with a smaller phi and
// ParamNet: the descriptor then says what the surface around a point looks like,
// not only where the point is, which the paper's xyz-only phi cannot.
Architecture ContextArchitecture();
// "paper" or "context"; throws kInvalidArgument on any other name.
Architecture ArchitectureForVariant(const std::string& variant);

// Channels of one neighbour pair feature (net/local_context.h).
inline constexpr int kLocalPairInputs = 5;
inline constexpr int kMaxLocalNeighbors = 256;

// Bounds the runtime accepts; they keep a corrupt or hostile header from asking
// for absurd allocations before its sizes are checked against the file.
inline constexpr int kMaxLayerWidth = 16384;
inline constexpr int kMaxSinkhornIterations = 1000;

// Throws r3pm::Error(kUnsupported) naming the first field this runtime cannot run:
// phi must start at 3 inputs, ParamNet at 4 and end its head at 2, GroupNorm groups
// must divide their layer's channels, one group count per normalized layer.
void ValidateArchitecture(const Architecture& architecture);

}  // namespace r3pm
