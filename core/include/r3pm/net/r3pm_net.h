#pragma once
// The R3PM-Net coarse registration (paper Sec. 3): features phi, ParamNet,
// affinity, Sinkhorn with slack, weighted Kabsch, iterated K times. Inference only,
// float32 Eigen. An R3pmNet is immutable after construction and may be shared by
// any number of threads; per-call scratch memory lives in a NetWorkspace.

#include <memory>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/net/weights.h"

namespace r3pm {

// Reusable buffers for the N x M matrices of one call (affinity, log-assignment);
// keep one per worker thread to avoid a multi-megabyte allocation per request.
class NetWorkspace {
 public:
  NetWorkspace();
  ~NetWorkspace();
  NetWorkspace(NetWorkspace&&) noexcept;
  NetWorkspace& operator=(NetWorkspace&&) noexcept;
  struct Buffers;
  Buffers& buffers() { return *buffers_; }

 private:
  std::unique_ptr<Buffers> buffers_;
};

struct CoarseIteration {
  Eigen::Matrix4f transform;  // absolute estimate after this iteration (source -> CAD)
  float beta = 0.0f;          // ParamNet's annealing parameter
  float alpha = 0.0f;         // ParamNet's outlier threshold
  float matched_mass = 0.0f;  // sum of M outside the slack row/column, / N
  // false: the match weights could not determine a rigid transform (nothing
  // matched, non-finite, fewer than 3 weighted points; see KabschDegeneracy), so
  // this iteration kept the previous estimate instead of failing the request.
  bool solved = true;
};

inline constexpr int kMaxCoarseIterations = 1000;

struct CoarseResult {
  Eigen::Matrix4f transform = Eigen::Matrix4f::Identity();  // source -> CAD, normalized units
  std::vector<CoarseIteration> iterations;
  Eigen::VectorXf match_weights;  // row sums of M in the last iteration (per source point)
  // The source's local-context descriptors (D_local x N, pose-invariant; the
  // bottom rows of Features()); empty in the paper's variant.
  Eigen::MatrixXf source_context;
};

class R3pmNet {
 public:
  explicit R3pmNet(Weights weights);
  static std::shared_ptr<const R3pmNet> Load(const std::filesystem::path& path);

  const Architecture& architecture() const { return weights_.architecture; }
  const Weights& weights() const { return weights_; }

  // phi: D x N descriptors of normalized points (Eq. mapping).
  Eigen::MatrixXf Features(const Points& points, int threads = 1) const;

  // K iterations of match + solve, from the identity. `cad_features` must be
  // Features(cad). Source and CAD are in normalized (unit-sphere) coordinates.
  // With `converged_step` > 0 the iterations end early once one moves no source
  // point by more than that (normalized units): the iteration is a fixed-point
  // map of the estimate, so the remaining ones would move it less still.
  CoarseResult Register(const Points& source, const Points& cad,
                        const Eigen::MatrixXf& cad_features, int iterations,
                        NetWorkspace& workspace, int threads = 1,
                        float converged_step = 0.0f) const;

 private:
  Weights weights_;
  struct Layers;
  std::shared_ptr<const Layers> layers_;
};

}  // namespace r3pm
