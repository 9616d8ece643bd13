// The demo's promise: the shipped model and pipeline register the bundled sample
// scan onto its CAD part; and each pose source of the hypotheses stage gets the
// one-sided scan of the bracket's 6 mm plates out of the start it is there for
// (the wrong face of a plate, a turn beyond GICP's basin, a slide along the
// part, a start turned far off), which the other sources alone do not.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <iostream>
#include <limits>
#include <numbers>
#include <utility>

#include "r3pm/common/error.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/pipeline/model_loading.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm {
namespace {

class BundledSampleTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    net_ = LoadModelOrDefault(R3PM_DEFAULT_MODEL, false).net;
    cad_ = CadLibrary::BuildModel(
        "angle_bracket", ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/angle_bracket.ply"),
        net_.get(), {});
    const std::string samples = std::string(R3PM_SOURCE_DIR) + "/models/samples/";
    scan_ = ReadPointCloud(samples + "angle_bracket_scan.ply");
    truth_ = ReadTransform(samples + "angle_bracket_scan.pose.txt");
  }
  // The truth turned by `degrees` about CAD axis `axis` through the CAD centroid.
  static Eigen::Matrix4d TurnedTruth(int axis, double degrees) {
    const Eigen::Vector3d centroid = cad_->evaluation_points.rowwise().mean().cast<double>();
    Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
    turn.topLeftCorner<3, 3>() =
        Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, Eigen::Vector3d::Unit(axis))
            .toRotationMatrix();
    turn.topRightCorner<3, 1>() = centroid - turn.topLeftCorner<3, 3>() * centroid;
    return turn * truth_;
  }
  static std::shared_ptr<const R3pmNet> net_;
  static std::shared_ptr<const CadModel> cad_;
  // Options for a start given as initial guess: no network unless asked, the
  // given sources, and a budget no machine runs out of (results do not depend
  // on the CPU's speed).
  static RegistrationOptions From(const Eigen::Matrix4d& start,
                                  std::initializer_list<HypothesisSource> sources,
                                  CoarseMethod coarse = CoarseMethod::kNone) {
    RegistrationOptions options;
    options.coarse = coarse;
    options.initial_guess = start;
    options.hypotheses.budget_ms = 60000;
    options.hypotheses.sources = 0;
    for (const HypothesisSource source : sources) options.hypotheses.sources |= SourceBit(source);
    return options;
  }
  static bool Solved(const RegistrationResult& r) {
    return RotationErrorDeg(truth_.topLeftCorner<3, 3>(), r.transform.topLeftCorner<3, 3>()) <
               1.0 &&
           TranslationError(truth_.topRightCorner<3, 1>(), r.transform.topRightCorner<3, 1>()) <
               0.5;  // mm
  }
  static PointCloud scan_;        // the bundled one-sided scan of the bracket
  static Eigen::Matrix4d truth_;  // its scan -> CAD pose
};
std::shared_ptr<const R3pmNet> BundledSampleTest::net_;
std::shared_ptr<const CadModel> BundledSampleTest::cad_;
PointCloud BundledSampleTest::scan_;
Eigen::Matrix4d BundledSampleTest::truth_;

TEST_F(BundledSampleTest, ShippedModelRegistersTheSampleScan) {
  const Registrar registrar(net_);
  for (uint64_t seed : {0, 1, 2}) {
    RegistrationOptions options;
    options.seed = seed;
    options.hypotheses.budget_ms = 60000;
    const RegistrationResult r = registrar.Register(scan_, *cad_, options);
    EXPECT_TRUE(Solved(r)) << seed;
    EXPECT_GT(r.quality.fitness, 0.95) << seed;
    EXPECT_EQ(r.verdict.status, VerdictStatus::kAligned) << seed << ": score " << r.verdict.score;
    EXPECT_GE(r.verdict.margin, options.hypotheses.ambiguity_margin) << seed;
    EXPECT_GE(r.record.hypotheses, 1) << seed;
  }
}

TEST_F(BundledSampleTest, LocalShiftsLeaveTheWrongFaceOfAPlate) {
  // Start from the truth moved by one plate thickness along the foot's normal
  // (CAD z): the scan of the outer faces then sits on the inner ones.
  Eigen::Matrix4d start = truth_;
  start(2, 3) -= 6.0;
  const Registrar registrar(net_);
  const RegistrationResult stuck =
      registrar.Register(scan_, *cad_, From(start, {HypothesisSource::kNetwork}));
  EXPECT_FALSE(Solved(stuck))
      << "the start must be a wrong-face minimum for this test to mean anything";
  EXPECT_EQ(stuck.record.hypotheses, 1);
  const RegistrationResult shifted = registrar.Register(
      scan_, *cad_, From(start, {HypothesisSource::kNetwork, HypothesisSource::kLocalShifts}));
  EXPECT_TRUE(Solved(shifted));
  EXPECT_EQ(shifted.record.winner, HypothesisSource::kLocalShifts);
  EXPECT_GT(shifted.verdict.score, stuck.verdict.score + 0.05);
}

TEST_F(BundledSampleTest, LocalTurnsRecoverAStartOffAboutOneAxis) {
  // Start from the truth turned about a CAD axis through the CAD centroid, by
  // more than GICP's basin: the shifts alone stay stuck, a turned start gets out.
  // Which turns are stuck and which rescued varies with the CPU and the build's
  // floating point (a GICP run from 40-60 degrees off is chaotic), so the test
  // tries both directions about each axis over a range of angles; that the
  // turns rescue some starts the shifts cannot reach does not vary.
  const Registrar registrar(net_);
  int stuck = 0, rescued = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double degrees : {-60.0, -55.0, -50.0, -45.0, -40.0, -35.0, -30.0, -25.0, 25.0, 30.0,
                                 35.0, 40.0, 45.0, 50.0, 55.0, 60.0}) {
      const Eigen::Matrix4d start = TurnedTruth(axis, degrees);
      const RegistrationResult shifted =
          registrar.Register(scan_, *cad_, From(start, {HypothesisSource::kLocalShifts}));
      if (Solved(shifted)) continue;  // the shifts reached it from this turn
      ++stuck;
      const RegistrationResult turned = registrar.Register(
          scan_, *cad_,
          From(start, {HypothesisSource::kLocalShifts, HypothesisSource::kLocalTurns}));
      if (Solved(turned) && turned.quality.fitness > 0.95) ++rescued;
    }
  }
  EXPECT_GE(stuck, 1)
      << "the shifts reached the truth from every turn: the test would mean nothing";
  EXPECT_GE(rescued, 1) << "the turns rescued none of the " << stuck
                        << " starts the shifts could not";
  std::cout << "local turns: " << rescued << " of " << stuck << " stuck starts rescued\n";
}

TEST_F(BundledSampleTest, FarShiftsReachAStartThatSlidFarAlongThePart) {
  // Start from the truth slid 3.5 steps (correspondence distances) along each
  // CAD principal axis in turn: beyond GICP's basin, within half a step of a
  // far shift.
  const Eigen::Matrix3f& axes = cad_->principal_axes;
  const Registrar registrar(net_);
  const double step_cad = FineSettings{}.max_correspondence_distance / cad_->normalization.scale;
  int rescued = 0;
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Matrix4d start = truth_;
    start.topRightCorner<3, 1>() += 3.5 * step_cad * axes.col(axis).cast<double>();
    const RegistrationResult stuck =
        registrar.Register(scan_, *cad_, From(start, {HypothesisSource::kNetwork}));
    if (Solved(stuck)) continue;  // GICP alone got there along this axis
    const RegistrationResult far =
        registrar.Register(scan_, *cad_, From(start, {HypothesisSource::kFarShifts}));
    EXPECT_TRUE(Solved(far)) << axis;
    EXPECT_EQ(far.record.winner, HypothesisSource::kFarShifts) << axis;
    ++rescued;
  }
  EXPECT_GE(rescued, 2)
      << "GICP alone reached the truth along most axes: the test would mean little";
}

TEST_F(BundledSampleTest, DescriptorConsensusRecoversAScanTurnedBeyondEveryLocalStart) {
  // The scan handed over turned by 150 deg about each CAD axis in turn (a wrong
  // initial guess): the network's soft matching and every local start stay far
  // off; the hypotheses from its local descriptors do not depend on the start.
  const Registrar registrar(net_);
  const std::initializer_list<HypothesisSource> local = {
      HypothesisSource::kLocalShifts, HypothesisSource::kLocalTurns, HypothesisSource::kFarShifts};
  int rescued = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Matrix4d start = TurnedTruth(axis, 150.0);
    const RegistrationResult without =
        registrar.Register(scan_, *cad_, From(start, local, CoarseMethod::kR3pm));
    RegistrationOptions options = From(start, local, CoarseMethod::kR3pm);
    options.hypotheses.sources |= SourceBit(HypothesisSource::kDescriptorConsensus);
    const RegistrationResult with = registrar.Register(scan_, *cad_, options);
    if (Solved(without)) continue;  // the local starts reached it from this side
    EXPECT_TRUE(Solved(with)) << axis;
    EXPECT_EQ(with.verdict.status, VerdictStatus::kAligned) << axis;
    ++rescued;
  }
  EXPECT_GE(rescued, 2)
      << "the local starts reached the truth from most turns: the test would mean little";
}

TEST_F(BundledSampleTest, TranslationVotesReachAScanSlidBeyondTheFarShifts) {
  // Start from the truth slid 7 steps along a diagonal of the CAD's principal
  // frame: past the furthest shift (4 steps) and off every axis the shifts
  // follow. At the right rotation the translation vote finds the truth wherever it is.
  const Eigen::Matrix3f& axes = cad_->principal_axes;
  const Registrar registrar(net_);
  const double step_cad = FineSettings{}.max_correspondence_distance / cad_->normalization.scale;
  int missed_without_vote = 0;
  for (const Eigen::Vector3f& direction :
       {Eigen::Vector3f(1, 1, 1), Eigen::Vector3f(1, -1, 1), Eigen::Vector3f(-1, 1, 1)}) {
    Eigen::Matrix4d start = truth_;
    start.topRightCorner<3, 1>() += 7.0 * step_cad * (axes * direction.normalized()).cast<double>();
    const RegistrationResult shifts = registrar.Register(
        scan_, *cad_,
        From(start, {HypothesisSource::kLocalShifts, HypothesisSource::kLocalTurns,
                     HypothesisSource::kFarShifts}));
    const RegistrationResult voted = registrar.Register(
        scan_, *cad_,
        From(start, {HypothesisSource::kLocalShifts, HypothesisSource::kLocalTurns,
                     HypothesisSource::kFarShifts, HypothesisSource::kTranslationVotes}));
    missed_without_vote += !Solved(shifts);
    EXPECT_TRUE(Solved(voted)) << direction.transpose();
    EXPECT_GT(voted.quality.fitness, 0.95) << direction.transpose();
  }
  EXPECT_GE(missed_without_vote, 1)
      << "the shifts and turns reached the truth from every start: the test would mean little";
}

TEST_F(BundledSampleTest, PlaneFacesRecoverAScanTurnedFarWithoutTheNetwork) {
  // The scan handed over turned by 150 deg about each CAD axis in turn, and no
  // network: every local start and vote stays far off. The bracket's plates
  // lie in three orientations and the scan sees two of them, so a pairing of
  // its face normals with the CAD's is the truth, wherever the start was.
  const Registrar registrar(net_);
  const std::initializer_list<HypothesisSource> local = {HypothesisSource::kLocalShifts,
                                                         HypothesisSource::kLocalTurns,
                                                         HypothesisSource::kTranslationVotes};
  int rescued = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Matrix4d start = TurnedTruth(axis, 150.0);
    const RegistrationResult without = registrar.Register(scan_, *cad_, From(start, local));
    RegistrationOptions options = From(start, local);
    options.hypotheses.sources |= SourceBit(HypothesisSource::kPlaneFaces);
    const RegistrationResult faces = registrar.Register(scan_, *cad_, options);
    if (Solved(without)) continue;  // a local start reached it from this side
    EXPECT_TRUE(Solved(faces)) << axis;
    ++rescued;
  }
  EXPECT_GE(rescued, 2)
      << "the local starts reached the truth from most turns: the test would mean little";
}

TEST_F(BundledSampleTest, PairVotesRecoverAScanTurnedFarWithoutTheNetwork) {
  // The scan handed over turned by 120 and 170 deg about each CAD axis, no
  // network, and only local starts besides: the pairs of oriented scan points
  // vote for the pose from the part's own pairs, wherever the start was.
  const Registrar registrar(net_);
  const std::initializer_list<HypothesisSource> local = {HypothesisSource::kLocalShifts,
                                                         HypothesisSource::kLocalTurns};
  int rescued = 0, tried = 0;
  for (const double degrees : {120.0, 170.0})
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Matrix4d start = TurnedTruth(axis, degrees);
      const RegistrationResult without = registrar.Register(scan_, *cad_, From(start, local));
      RegistrationOptions options = From(start, local);
      options.hypotheses.sources |= SourceBit(HypothesisSource::kPairVotes);
      const RegistrationResult voted = registrar.Register(scan_, *cad_, options);
      if (Solved(without)) continue;  // a local start reached it from this side
      ++tried;
      rescued += Solved(voted);
    }
  EXPECT_GE(tried, 4)
      << "the local starts reached the truth from most turns: the test would mean little";
  EXPECT_EQ(rescued, tried);
}

TEST_F(BundledSampleTest, AScanOfAnotherPartIsNotAligned) {
  // The bracket's scan against every other bundled part: whatever pose fits
  // best, it does not explain the scan as its own part does.
  const Registrar registrar(net_);
  RegistrationOptions options;
  options.hypotheses.budget_ms = 60000;
  const double own = registrar.Register(scan_, *cad_, options).verdict.score;
  for (const char* other : {"flange", "shaft", "base_plate", "round_peg"}) {
    const auto cad = CadLibrary::BuildModel(
        other, ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/" + other + ".ply"), net_.get(), {});
    const RegistrationResult r = registrar.Register(scan_, *cad, options);
    EXPECT_NE(r.verdict.status, VerdictStatus::kAligned) << other << ": score " << r.verdict.score;
    EXPECT_LT(r.verdict.score, own - 0.2) << other;
  }
}

TEST_F(BundledSampleTest, TheCadModelKnowsTheBracketsThreeFaceOrientations) {
  // The foot, the upright and the plates' long edges: three perpendicular
  // directions from the mesh's own facet normals, the two plates first.
  const std::vector<FaceDirection>& faces = cad_->face_directions;
  ASSERT_GE(faces.size(), 3u);
  for (size_t i = 0; i < 3; ++i)
    for (size_t j = 0; j < i; ++j)
      EXPECT_LT(std::abs(faces[i].direction.dot(faces[j].direction)),
                std::sin(3.0 * std::numbers::pi / 180.0));
  double share = 0;
  for (const FaceDirection& f : faces) share += f.share;
  EXPECT_LE(share, 1.0 + 1e-9);
  EXPECT_GT(faces[0].share + faces[1].share, 0.6);
  EXPECT_GT(faces[2].share, 0.05);
}

}  // namespace
}  // namespace r3pm
