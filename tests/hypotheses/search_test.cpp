// The search's loop: what the budget, the deadline and the verdict's early
// stop end; the record of what ran; the settings' checks; placements that
// differ only by the part's symmetry.

#include "r3pm/hypotheses/search.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/hypotheses/sources.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/synth/depth_camera.h"

namespace r3pm {
namespace {

class SearchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cad_ = CadLibrary::BuildModel(
        "angle_bracket", ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/angle_bracket.ply"),
        nullptr, {});
    const DepthFrame frame = SimulateDepthFrame(
        ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/angle_bracket.ply"), {}, 11);
    const Eigen::Matrix4d n = SimilarityMatrix(cad_->normalization);
    PointCloud cloud;
    cloud.points = TransformPoints(n, frame.cloud.points);
    scan_ = new Points(Subsample(cloud, 1024, SubsampleMethod::kRandom, 1).points);
    verification_ = new Points(Subsample(cloud, 4096, SubsampleMethod::kRandom, 2).points);
    truth_ =
        (n * InverseRigid(frame.camera_from_part) * SimilarityMatrix(cad_->normalization.Inverse()))
            .cast<float>();
  }
  static void TearDownTestSuite() {
    delete scan_;
    delete verification_;
  }
  static SearchInput Input(const Eigen::Matrix4f& estimate) {
    SearchInput input{.scan = *scan_, .verification_scan = *verification_, .cad = *cad_};
    input.estimate = estimate;
    input.sensor = cad_->normalization.translation;
    input.tau = 0.01 * cad_->bounding_box_diagonal * cad_->normalization.scale;
    return input;
  }
  static double RotationOff(const Eigen::Matrix4f& a, const Eigen::Matrix4f& b) {
    const double c =
        ((a.topLeftCorner<3, 3>() * b.topLeftCorner<3, 3>().transpose()).trace() - 1.0) / 2.0;
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  }
  static std::shared_ptr<const CadModel> cad_;
  static Points* scan_;
  static Points* verification_;
  static Eigen::Matrix4f truth_;
};
std::shared_ptr<const CadModel> SearchTest::cad_;
Points* SearchTest::scan_ = nullptr;
Points* SearchTest::verification_ = nullptr;
Eigen::Matrix4f SearchTest::truth_;

TEST_F(SearchTest, ARightEstimateIsAlignedOnceItsFlipsAreRuledOut) {
  HypothesisSettings settings;
  settings.budget_ms = 60000;
  const SearchResult r = SearchHypotheses(Input(truth_), FineSettings{}, settings);
  EXPECT_EQ(r.verdict.status, VerdictStatus::kAligned)
      << r.verdict.score << " margin " << r.verdict.margin;
  EXPECT_LT(RotationOff(r.best.fine.transform, truth_), 2.0);
  EXPECT_EQ(r.best.source, HypothesisSource::kNetwork);
  // The estimate scores as a stop needs, so its flips (the likeliest rival)
  // run straight after it, and the verdict ends the search there.
  ASSERT_EQ(r.sources.size(), 2u);
  EXPECT_EQ(r.sources.front().source, HypothesisSource::kNetwork);
  EXPECT_EQ(r.sources.back().source, HypothesisSource::kSymmetricFlips);
  EXPECT_FALSE(r.budget_spent);
  int probed = 0;
  for (const SourceRecord& source : r.sources) probed += source.hypotheses;
  EXPECT_EQ(r.hypotheses, probed);
  EXPECT_GE(r.verdict.margin, settings.ambiguity_margin);
}

TEST_F(SearchTest, WithoutTheEarlyStopEverySourceRuns) {
  HypothesisSettings settings;
  settings.budget_ms = 60000;
  settings.stop_when_aligned = false;
  const SearchResult r = SearchHypotheses(Input(truth_), FineSettings{}, settings);
  uint32_t ran = 0;
  for (const SourceRecord& s : r.sources) ran |= SourceBit(s.source);
  // Descriptor consensus needs the network's descriptors, which this input lacks.
  EXPECT_EQ(ran | SourceBit(HypothesisSource::kDescriptorConsensus), kAllHypothesisSources);
  EXPECT_EQ(r.verdict.status, VerdictStatus::kAligned);
  EXPECT_LT(RotationOff(r.best.fine.transform, truth_), 2.0);
}

TEST_F(SearchTest, AZeroBudgetProbesTheEstimateAndItsFlipsAndSaysSo) {
  HypothesisSettings settings;
  settings.budget_ms = 0;
  const SearchResult r = SearchHypotheses(Input(truth_), FineSettings{}, settings);
  // No verdict without the answer's flips: they run past the budget.
  ASSERT_EQ(r.sources.size(), 2u);
  EXPECT_EQ(r.sources.front().source, HypothesisSource::kNetwork);
  EXPECT_EQ(r.sources.front().hypotheses, 1);
  EXPECT_EQ(r.sources.back().source, HypothesisSource::kSymmetricFlips);
  EXPECT_TRUE(r.budget_spent);
  EXPECT_LT(RotationOff(r.best.fine.transform, truth_), 2.0);
  // A deadline already reached ends the probing, flips included.
  settings.budget_ms = 60000;
  SearchInput input = Input(truth_);
  input.deadline = std::chrono::steady_clock::now();
  const SearchResult late = SearchHypotheses(input, FineSettings{}, settings);
  EXPECT_EQ(late.hypotheses, 1);
  EXPECT_TRUE(late.budget_spent);
}

TEST_F(SearchTest, AnEstimateTurnedEndForEndIsFoundByTheFlips) {
  Eigen::Matrix4f turn = Eigen::Matrix4f::Identity();
  turn.topLeftCorner<3, 3>() =
      Eigen::AngleAxisf(std::numbers::pi_v<float>, cad_->principal_axes.col(2)).toRotationMatrix();
  turn.topRightCorner<3, 1>() =
      cad_->fine_centroid - turn.topLeftCorner<3, 3>() * cad_->fine_centroid;
  HypothesisSettings settings;
  settings.budget_ms = 60000;
  settings.sources = SourceBit(HypothesisSource::kSymmetricFlips);
  // Probes keep their starts: GICP from the turned estimate drifts by an
  // amount that differs between CPUs, and the flips turn whatever it reached.
  FineSettings fixed;
  fixed.method = FineMethod::kNone;
  const SearchResult r = SearchHypotheses(Input(turn * truth_), fixed, settings);
  EXPECT_LT(RotationOff(r.best.fine.transform, truth_), 2.0);
  EXPECT_EQ(r.best.source, HypothesisSource::kSymmetricFlips);
  EXPECT_EQ(r.verdict.status, VerdictStatus::kAligned);
  // The turned estimate is a different placement, scored well below.
  ASSERT_TRUE(r.runner_up.has_value());
  EXPECT_LT(r.runner_up->score.score, r.best.score.score - settings.ambiguity_margin);
}

TEST_F(SearchTest, SourcesThatRankManyCandidatesStopOnceTheBudgetIsSpent) {
  // The bracket's plane faces give many rotations to rank; with the budget
  // spent the source ranks none and proposes nothing, so it cannot overrun.
  HypothesisContext context{.scan = *scan_, .cad = *cad_};
  context.estimate = context.best = truth_;
  context.sensor = cad_->normalization.translation;
  context.fitness = [](const Eigen::Matrix4f&) { return 0.5; };
  for (const HypothesisSource kind :
       {HypothesisSource::kPlaneFaces, HypothesisSource::kPairVotes}) {
    const std::unique_ptr<PoseSource> source = MakePoseSource(kind);
    context.out_of_time = [] { return false; };
    EXPECT_FALSE(source->Propose(context).empty()) << ToString(kind);
    int asked = 0;
    context.out_of_time = [&] { return ++asked > 0; };
    const std::vector<Eigen::Matrix4f> late = source->Propose(context);
    EXPECT_GT(asked, 0) << ToString(kind) << " never asked whether the budget is spent";
    if (kind == HypothesisSource::kPlaneFaces) {
      EXPECT_TRUE(late.empty());
    }
  }
}

TEST_F(SearchTest, StillWantedCanAbandonTheSearch) {
  int calls = 0;
  const auto abandon = [&](SearchPhase) {
    if (++calls == 3) throw Error(ErrorCode::kCancelled, "cancelled");
  };
  HypothesisSettings settings;
  settings.budget_ms = 60000;
  EXPECT_THROW(SearchHypotheses(Input(truth_), FineSettings{}, settings, abandon), Error);
  EXPECT_EQ(calls, 3);
}

TEST_F(SearchTest, PlacementsThatDifferBySymmetryAreTheSame) {
  EXPECT_TRUE(SamePlacement(truth_, truth_, *cad_, 1.0, 0.01));
  Eigen::Matrix4f off = truth_;
  off.topRightCorner<3, 1>() += Eigen::Vector3f(0.3f, 0, 0);
  EXPECT_FALSE(SamePlacement(truth_, off, *cad_, 10.0, 0.1));
  // The flange's six-fold turn is its own placement.
  const auto flange = CadLibrary::BuildModel(
      "flange", ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/flange.ply"), nullptr, {});
  ASSERT_GE(flange->symmetry.transforms.size(), 2u);
  const Eigen::Matrix4d n = SimilarityMatrix(flange->normalization);
  const Eigen::Matrix4d n_inverse = SimilarityMatrix(flange->normalization.Inverse());
  const Eigen::Matrix4f s = (n * flange->symmetry.transforms[1] * n_inverse).cast<float>();
  const Eigen::Matrix4f pose = Eigen::Matrix4f::Identity();
  EXPECT_TRUE(SamePlacement(pose, s * pose, *flange, 2.0, 0.02));
  Eigen::Matrix4f turned = Eigen::Matrix4f::Identity();
  turned.topLeftCorner<3, 3>() =
      Eigen::AngleAxisf(0.5f, Eigen::Vector3f(1, 0, 0)).toRotationMatrix();
  EXPECT_FALSE(SamePlacement(pose, turned, *flange, 10.0, 0.1));
}

TEST(HypothesisSettings, OutOfRangeFieldsAreNamed) {
  const auto fails = [](auto change, const std::string& field) {
    HypothesisSettings s;
    change(s);
    try {
      s.Validate();
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << field << " was accepted";
  };
  HypothesisSettings{}.Validate();
  fails([](HypothesisSettings& s) { s.budget_ms = -1; }, "budget_ms");
  fails([](HypothesisSettings& s) { s.budget_ms = std::numeric_limits<double>::quiet_NaN(); },
        "budget_ms");
  fails([](HypothesisSettings& s) { s.budget_ms = 1e9; }, "budget_ms");
  fails([](HypothesisSettings& s) { s.sources = 1u << 20; }, "sources");
  fails([](HypothesisSettings& s) { s.probe_points = 8; }, "probe_points");
  fails([](HypothesisSettings& s) { s.probe_iterations = 0; }, "probe_iterations");
  fails([](HypothesisSettings& s) { s.finalists = 0; }, "finalists");
  fails([](HypothesisSettings& s) { s.accept_score = 1.5; }, "accept_score");
  fails([](HypothesisSettings& s) { s.ambiguity_margin = -0.1; }, "ambiguity_margin");
}

TEST(HypothesisSettings, SourceListsRoundTrip) {
  EXPECT_EQ(HypothesisSourcesFromList("all"), kAllHypothesisSources);
  const uint32_t two = HypothesisSourcesFromList("plane-faces,far-shifts");
  EXPECT_EQ(two, SourceBit(HypothesisSource::kNetwork) | SourceBit(HypothesisSource::kPlaneFaces) |
                     SourceBit(HypothesisSource::kFarShifts))
      << "the network's estimate always runs";
  EXPECT_EQ(HypothesisSourcesFromList(HypothesisSourcesToList(two)), two);
  for (int i = 0; i < kHypothesisSourceCount; ++i) {
    const auto source = static_cast<HypothesisSource>(i);
    EXPECT_EQ(HypothesisSourceFromString(ToString(source)), source);
  }
  EXPECT_THROW(HypothesisSourcesFromList("network,magic"), Error);
  EXPECT_EQ(std::string(ToString(VerdictStatus::kAmbiguous)), "ambiguous");
}

}  // namespace
}  // namespace r3pm
