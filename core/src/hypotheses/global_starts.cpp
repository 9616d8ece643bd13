// Sources that do not need the estimate to be close: a Hough vote for the
// translation at the best rotation (a scan that slid along the part by any
// distance), RANSAC over the network's pose-invariant descriptors, the
// rotations that lay the scan's plane faces onto the part's, and the poses the
// scan's oriented point pairs vote for.
#include <algorithm>
#include <numeric>

#include "r3pm/geometry/face_orientations.h"
#include "r3pm/geometry/point_pair_votes.h"
#include "r3pm/geometry/sampling.h"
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
constexpr int kPairStarts = 8;
constexpr int kPairRevoted = 4;  // of the votes, the best-fitting whose translation is voted
constexpr Eigen::Index kPairScenePoints = 300;  // scan points paired; their first 60 vote

using Ranked = std::vector<std::pair<double, Eigen::Matrix4f>>;

bool OutOfTime(const HypothesisContext& c) {
  return c.out_of_time && c.out_of_time();
}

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
      if (OutOfTime(c)) break;
      Eigen::Matrix4f start = Eigen::Matrix4f::Identity();
      start.topLeftCorner<3, 3>() = rotation;
      start.topRightCorner<3, 1>() = c.cad.fine_centroid - rotation * centroid;
      AddVoted(c, start, 2, true, ranked);
    }
    return BestFitting(ranked, kFaceStarts);
  }
};

class PairVotes final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kPairVotes; }
  bool anchored() const override { return false; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    if (!c.cad.point_pairs || c.cad.point_pairs->empty() || c.scan.cols() < 16) return {};
    const std::vector<Eigen::Index> picked =
        FarthestPointIndices(c.scan, std::min(kPairScenePoints, c.scan.cols()), c.seed);
    Points scene(3, static_cast<Eigen::Index>(picked.size()));
    for (size_t i = 0; i < picked.size(); ++i)
      scene.col(static_cast<Eigen::Index>(i)) = c.scan.col(picked[i]);
    // Without a sensor the normals' sign is only consistent: vote with both.
    const KdTree cloud(c.scan);
    const PointPairModel& pairs = *c.cad.point_pairs;
    std::vector<PoseVote> votes;
    if (c.sensor) {
      votes = pairs.Vote(scene, NormalsFacing(cloud, scene, *c.sensor, false), {});
    } else {
      const Normals normals = ConsistentNormals(cloud, scene);
      votes = pairs.Vote(scene, normals, {});
      const std::vector<PoseVote> flipped = pairs.Vote(scene, -normals, {});
      votes.insert(votes.end(), flipped.begin(), flipped.end());
    }
    // A vote's rotation is within a bin of the truth, its translation within
    // the part's sample spacing, which can exceed GICP's basin on a small
    // part: the best-fitting few are also tried at the translation the vote at
    // their rotation finds.
    Ranked raw;
    for (const PoseVote& vote : votes) {
      if (OutOfTime(c)) break;
      raw.emplace_back(c.fitness(vote.pose), vote.pose);
    }
    Ranked ranked = raw;
    for (const Eigen::Matrix4f& pose : BestFitting(raw, kPairRevoted)) {
      if (OutOfTime(c)) break;
      AddVoted(c, pose, 1, true, ranked);
    }
    return BestFitting(ranked, kPairStarts);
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
    case HypothesisSource::kPairVotes:
      return std::make_unique<PairVotes>();
    default:
      return nullptr;
  }
}

}  // namespace r3pm
