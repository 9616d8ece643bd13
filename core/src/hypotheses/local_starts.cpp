// Sources near a pose: the network's estimate itself, and the best pose so far
// shifted, turned or flipped about the part's principal axes (the normals of
// its plates and the directions it is long in, whatever its orientation in
// its file). A one-sided scan of a thin wall fits either face, a coarse
// estimate is often off about one axis by more than GICP's basin, and a scan
// that sees one side of an elongated part fits it turned end for end.
#include <Eigen/Geometry>
#include <numbers>

#include "r3pm/pipeline/cad_library.h"
#include "source_families.h"

namespace r3pm {
namespace {

// Turned about `axis` through the CAD centroid, after `pose`.
Eigen::Matrix4f TurnedAboutCentroid(const Eigen::Matrix4f& pose, const CadModel& cad,
                                    const Eigen::Vector3f& axis, float radians) {
  Eigen::Matrix4f turn = Eigen::Matrix4f::Identity();
  turn.topLeftCorner<3, 3>() = Eigen::AngleAxisf(radians, axis).toRotationMatrix();
  turn.topRightCorner<3, 1>() = cad.fine_centroid - turn.topLeftCorner<3, 3>() * cad.fine_centroid;
  return turn * pose;
}

std::vector<Eigen::Matrix4f> Shifted(const HypothesisContext& c, int first_step, int last_step) {
  std::vector<Eigen::Matrix4f> starts;
  for (int steps = first_step; steps <= last_step; ++steps)
    for (int axis = 0; axis < 3; ++axis)
      for (const float sign : {1.0f, -1.0f}) {
        Eigen::Matrix4f start = c.best;
        start.topRightCorner<3, 1>() +=
            sign * static_cast<float>(steps) * c.step * c.cad.principal_axes.col(axis);
        starts.push_back(start);
      }
  return starts;
}

class NetworkEstimate final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kNetwork; }
  bool anchored() const override { return false; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    return {c.estimate};
  }
};

// Half turns about each principal axis (the end-for-end confusions of a part
// seen from one side), then quarter turns about the axis of largest moment (a
// square plate about its normal): the placements a near-symmetric part is
// confused with. Whichever
// of them the scan cannot tell from the best pose makes the verdict ambiguous.
class SymmetricFlips final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kSymmetricFlips; }
  bool anchored() const override { return true; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    const float half = std::numbers::pi_v<float>;
    std::vector<Eigen::Matrix4f> starts;
    // Columns in ascending moments: the half turn about the axis across a long part first.
    for (int axis = 2; axis >= 0; --axis)
      starts.push_back(TurnedAboutCentroid(c.best, c.cad, c.cad.principal_axes.col(axis), half));
    for (const float sign : {1.0f, -1.0f})
      starts.push_back(
          TurnedAboutCentroid(c.best, c.cad, c.cad.principal_axes.col(2), sign * half / 2));
    return starts;
  }
};

class LocalShifts final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kLocalShifts; }
  bool anchored() const override { return true; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    return Shifted(c, 1, 1);
  }
};

class FarShifts final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kFarShifts; }
  bool anchored() const override { return true; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    return Shifted(c, 2, kFarShiftSteps);
  }
};

class LocalTurns final : public PoseSource {
 public:
  HypothesisSource kind() const override { return HypothesisSource::kLocalTurns; }
  bool anchored() const override { return true; }
  std::vector<Eigen::Matrix4f> Propose(const HypothesisContext& c) const override {
    const auto turn = static_cast<float>(kLocalTurnDeg * std::numbers::pi / 180.0);
    std::vector<Eigen::Matrix4f> starts;
    for (int axis = 0; axis < 3; ++axis)
      for (const float sign : {1.0f, -1.0f})
        starts.push_back(
            TurnedAboutCentroid(c.best, c.cad, c.cad.principal_axes.col(axis), sign * turn));
    return starts;
  }
};

}  // namespace

std::unique_ptr<PoseSource> MakeLocalSource(HypothesisSource kind) {
  switch (kind) {
    case HypothesisSource::kNetwork:
      return std::make_unique<NetworkEstimate>();
    case HypothesisSource::kSymmetricFlips:
      return std::make_unique<SymmetricFlips>();
    case HypothesisSource::kLocalShifts:
      return std::make_unique<LocalShifts>();
    case HypothesisSource::kFarShifts:
      return std::make_unique<FarShifts>();
    case HypothesisSource::kLocalTurns:
      return std::make_unique<LocalTurns>();
    default:
      return nullptr;
  }
}

}  // namespace r3pm
