// Sources that do not need the estimate to be close: a Hough vote for the
// translation at the best rotation (a scan that slid along the part by any
// distance), RANSAC over the network's pose-invariant descriptors, and the
// rotations that lay the scan's plane faces onto the part's.
#include <algorithm>
#include <numeric>

#include "r3pm/geometry/face_orientations.h"
#include "r3pm/geometry/translation_vote.h"
#include "r3pm/net/context_hypotheses.h"
#include "r3pm/pipeline/cad_library.h"
#include "source_families.h"

namespace r3pm {
namespace {

constexpr int kVotedStarts = 3;  // docs/TUNING.md, "Hypotheses"
constexpr int kDescriptorStarts = 4;
constexpr int kFaceStarts = 3;
constexpr int kFaceRotations = 16;  // rotations voted, of up to 128 pairings

using Ranked = std::vector<std::pair<double, Eigen::Matrix4f>>;

std::vector<Eigen::Matrix4f> BestFitting(const Ranked& ranked, int count) {
  std::vector<size_t> order(ranked.size());
  std::iota(order.begin(), order.end(), size_t{0});
  // Indices, not the pairs: std::stable_sort's buffer ignores Eigen's alignment.
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return ranked[a].first > ranked[b].first; });
  std::vector<Eigen::Matrix4f> starts;
  for (size_t i = 0; i < order.size() && starts.size() < static_cast<size_t>(count); ++i)
    starts.push_back(ranked[order[i]].second);
  return starts;
}

// `pose` moved to each of the `peaks` translations the vote at its rotation
// finds; `coarse` votes with a quarter of the point pairs (for ranking many rotations).
void AddVoted(const HypothesisContext& c, const Eigen::Matrix4f& pose, int peaks, bool coarse,
              Ranked& ranked) {
  const Points moved =
      (pose.topLeftCorner<3, 3>() * c.scan).colwise() + pose.topRightCorner<3, 1>();
  TranslationVoteOptions options;
  options.cell =
      0.5 * c.step;  // a start within a quarter step of the peak is well inside GICP's basin
  options.max_peaks = peaks;
  if (coarse) options.max_source /= 2, options.max_target /= 2;
  for (const TranslationPeak& peak : VoteTranslations(moved, c.cad.fine_points, options)) {
    Eigen::Matrix4f start = pose;
    start.topRightCorner<3, 1>() += peak.translation;
    ranked.emplace_back(c.fitness(start), start);
  }
}

class TranslationVotes final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kTranslationVotes; }
  bool anchored() const override { return true; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    Ranked ranked;
    AddVoted(c, c.best, 2 * kVotedStarts, false, ranked);
    return BestFitting(ranked, kVotedStarts);
  }
};

class DescriptorConsensus final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kDescriptorConsensus; }
  bool anchored() const override { return false; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    if (c.network_source == nullptr || c.source_context == nullptr) return {};
    const Eigen::Index dim = c.source_context->rows();
    if (dim == 0 || c.cad.network_features.rows() < dim) return {};
    ContextHypothesisOptions options;
    options.max_hypotheses = kDescriptorStarts;
    options.seed = c.seed;
    std::vector<Eigen::Matrix4f> starts;
    for (const PoseHypothesis& p :
         ContextHypotheses(*c.network_source, *c.source_context, c.cad.network_points,
                           c.cad.network_features.bottomRows(dim), options))
      starts.push_back(p.transform);
    return starts;
  }
};

class PlaneFaces final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kPlaneFaces; }
  bool anchored() const override { return false; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    FaceOrientationOptions options;
    options.max_hypotheses = kFaceRotations;
    const std::vector<Eigen::Matrix3f> rotations = FaceOrientationHypotheses(
        DominantFaceDirections(c.scan, kScanFaceDirections), c.cad.face_directions, options);
    const Eigen::Vector3f centroid = c.scan.rowwise().mean();
    Ranked ranked;
    for (const Eigen::Matrix3f& rotation : rotations) {
      Eigen::Matrix4f start = Eigen::Matrix4f::Identity();
      start.topLeftCorner<3, 3>() = rotation;
      start.topRightCorner<3, 1>() = c.cad.fine_centroid - rotation * centroid;
      AddVoted(c, start, 2, true, ranked);
    }
    return BestFitting(ranked, kFaceStarts);
  }
};

}  // namespace

std::unique_ptr<PoseSource> MakeGlobalSource(HypothesisSource kind) {
  switch (kind) {
    case HypothesisSource::kTranslationVotes:
      return std::make_unique<TranslationVotes>();
    case HypothesisSource::kDescriptorConsensus:
      return std::make_unique<DescriptorConsensus>();
    case HypothesisSource::kPlaneFaces:
      return std::make_unique<PlaneFaces>();
    default:
      return nullptr;
  }
}

}  // namespace r3pm
