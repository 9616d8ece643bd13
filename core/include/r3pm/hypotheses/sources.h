#pragma once
// Pose sources of the hypotheses stage (docs/ARCHITECTURE.md §2, step 4): each
// proposes starts for the fine alignment from what it knows (the network's
// estimate, the best pose so far, the part's axes, faces and descriptors).
// The search (search.h) probes, scores and ranks whatever they propose; a source
// knows nothing of scoring, and of the budget only when to stop ranking.

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/hypotheses/settings.h"

namespace r3pm {

struct CadModel;

// Poses map the normalized scan frame into the CAD model's normalized frame.
struct HypothesisContext {
  const Points& scan;  // the scan's fine-stage points, normalized scan frame
  const CadModel& cad;
  Eigen::Matrix4f estimate = Eigen::Matrix4f::Identity();  // the coarse stage's
  Eigen::Matrix4f best = Eigen::Matrix4f::Identity();      // the best-scoring pose so far
  float step = 0.1f;  // the fine stage's correspondence distance: its basin
  // The network's view for descriptor consensus: its source points and their
  // local-context rows; empty without the context variant.
  const Points* network_source = nullptr;
  const Eigen::MatrixXf* source_context = nullptr;
  // The sensor, normalized scan frame, when known: the scan's normals face it.
  std::optional<Eigen::Vector3f> sensor{};
  // Share of the scan within tau of the CAD under a pose: for sources that
  // rank many candidates before proposing a few.
  std::function<double(const Eigen::Matrix4f&)> fitness{};
  // Whether the probing budget is spent: a source that ranks many candidates
  // stops there and proposes what it has ranked (the budget then ends the search).
  std::function<bool()> out_of_time{};
  uint64_t seed = 0;
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  virtual HypothesisSource kind() const = 0;
  // Whether the proposals depend on HypothesisContext::best (then they are
  // asked again when the best pose changes).
  virtual bool anchored() const = 0;
  // Starts, most promising first; may be empty.
  virtual std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& context) const = 0;
};

std::unique_ptr<PoseSource> MakePoseSource(HypothesisSource kind);

}  // namespace r3pm
