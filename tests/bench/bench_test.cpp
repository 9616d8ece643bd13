// r3pm-bench's protocol generators, scoring and P3 manifest loader.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>
#include <numbers>

#include "bench/bench_pair.h"
#include "bench/methods.h"
#include "bench/p3_manifest.h"
#include "bench/report.h"
#include "bench/scoring.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/model_loading.h"
#include "r3pm/synth/marching_tetrahedra.h"
#include "r3pm/synth/sdf_primitives.h"
#include "support/temp_dir.h"

namespace r3pm::bench {
namespace {

ShapePool GeneratedPool(int count, uint64_t first = 2'000'000) {
  ShapePoolSettings s;
  s.part_resolution = 24;  // coarse parts: enough for protocol checks, quick to build
  ShapePool pool(s);
  pool.AddGeneratedParts(first, count);
  return pool;
}

ProtocolRequest Request(PairProtocol protocol, std::vector<uint64_t> seeds, int limit = -1) {
  ProtocolRequest r;
  r.settings = ProtocolSettings(protocol);
  r.seeds = std::move(seeds);
  r.limit = limit;
  return r;
}

bool BitEqual(const Points& a, const Points& b) {
  return a.cols() == b.cols() && std::equal(a.data(), a.data() + a.size(), b.data());
}

TEST(BenchProtocols, PairIsReproducibleBitForBitFromSeedAndShape) {
  const ShapePool pool = GeneratedPool(3);
  for (PairProtocol p : {PairProtocol::kP1, PairProtocol::kP1Partial, PairProtocol::kP2}) {
    const auto a = MakeProtocolPairs(pool, Request(p, {1, 2}));
    const auto b = MakeProtocolPairs(pool, Request(p, {1, 2}));
    // A smaller --limit or a different seed list leaves the pair of (seed 2, shape 0) as it was.
    const auto c = MakeProtocolPairs(pool, Request(p, {2}, 1));
    ASSERT_EQ(a.size(), 6u);
    ASSERT_EQ(c.size(), 1u);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_TRUE(BitEqual(a[i].source, b[i].source)) << ToString(p) << " pair " << i;
      EXPECT_TRUE(BitEqual(a[i].target, b[i].target));
      EXPECT_EQ(a[i].ground_truth.front(), b[i].ground_truth.front());
    }
    EXPECT_TRUE(BitEqual(a[3].source, c[0].source)) << ToString(p);
    EXPECT_EQ(a[3].ground_truth.front(), c[0].ground_truth.front());
    EXPECT_NE(a[0].ground_truth.front(), a[3].ground_truth.front()) << "seeds must differ";
  }
}

TEST(BenchProtocols, SizesFollowArchitecture) {
  const ShapePool pool = GeneratedPool(1);
  const auto p1 = MakeProtocolPairs(pool, Request(PairProtocol::kP1, {1}));
  EXPECT_EQ(p1[0].source.cols(), 2000);
  EXPECT_EQ(p1[0].target.cols(), 2000);
  const auto partial = MakeProtocolPairs(pool, Request(PairProtocol::kP1Partial, {1}));
  // 1024 points per side, drawn from what the 70 % crop keeps.
  EXPECT_EQ(partial[0].source.cols(), 1024);
  EXPECT_EQ(partial[0].target.cols(), 1024);
  EXPECT_LE(partial[0].initial_rotation_deg, 45.0 * std::sqrt(3.0));
}

PoolShape SolidShape(const std::string& name, const Solid& solid) {
  PoolShape s;
  s.name = name;
  s.category = "test";
  s.mesh = MeshSolid(solid, 64);
  s.surface = SampleSurfaceUniform(s.mesh, 4096, 0).points;
  return s;
}

Eigen::Matrix4d TurnAbout(const Eigen::Vector3d& axis, double deg, const Eigen::Vector3d& centre) {
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  t.topRightCorner<3, 1>() = centre - t.topLeftCorner<3, 3>() * centre;
  return t;
}

PairScore ScoreEstimate(const BenchPair& pair, const Eigen::Matrix4d& estimate) {
  const KdTree tree(pair.target);
  MethodRun run;
  run.transform = estimate;
  return ScorePair(pair, tree, GroundTruthFit(pair, tree), run, Method::kR3pmGicp);
}

TEST(BenchProtocols, SymmetricPartIsScoredAgainstEveryValidPose) {
  // A 1.0 x 0.6 x 0.3 box: the half turns about its three axes map it onto itself.
  ShapePool pool;
  pool.Add(SolidShape("box", Box(Eigen::AlignedBox3d(Eigen::Vector3d(-0.5, -0.3, -0.15),
                                                     Eigen::Vector3d(0.5, 0.3, 0.15)))));
  for (PairProtocol p : {PairProtocol::kP1, PairProtocol::kP2}) {
    const BenchPair pair = MakeProtocolPairs(pool, Request(p, {1})).front();
    ASSERT_EQ(pair.ground_truth.size(), 4u) << ToString(p);
    EXPECT_FALSE(pair.symmetry_axis);
    // The box turned end for end about its short axis: right, though not the generated pose.
    const Eigen::Matrix4d flipped =
        TurnAbout(Eigen::Vector3d::UnitZ(), 180.0, Eigen::Vector3d::Zero()) *
        pair.ground_truth.front();
    const PairScore s = ScoreEstimate(pair, flipped);
    EXPECT_TRUE(s.success) << ToString(p) << " RRE " << s.rre << " RTE " << s.rte;
    EXPECT_LT(s.rre, 1.5);
    EXPECT_FALSE(s.generated_pose_success);
    // A quarter turn about its long axis is no symmetry: a failure either way.
    const PairScore wrong =
        ScoreEstimate(pair, TurnAbout(Eigen::Vector3d::UnitX(), 90.0, Eigen::Vector3d::Zero()) *
                                pair.ground_truth.front());
    EXPECT_FALSE(wrong.success);
    EXPECT_NEAR(wrong.rre, 90.0, 1.5);
    // Without the symmetry search only the generated pose counts.
    ProtocolRequest plain = Request(p, {1});
    plain.part_symmetries = false;
    const BenchPair generated_only = MakeProtocolPairs(pool, plain).front();
    ASSERT_EQ(generated_only.ground_truth.size(), 1u);
    EXPECT_FALSE(ScoreEstimate(generated_only, flipped).success);
    EXPECT_TRUE(ScoreEstimate(generated_only, generated_only.ground_truth.front()).success);
  }
}

TEST(BenchProtocols, TurnedPartIsScoredByItsAxisAtItsCentroid) {
  // A round bar off the origin: a turn about its own axis is right, one about a
  // parallel axis through the origin moves it and is wrong.
  ShapePool pool;
  pool.Add(SolidShape("bar", Cylinder(Axis::kZ, Eigen::Vector2d(0.2, 0.1), 0.25, -0.8, 0.8)));
  const BenchPair pair = MakeProtocolPairs(pool, Request(PairProtocol::kP1, {1})).front();
  ASSERT_TRUE(pair.symmetry_axis);
  ASSERT_TRUE(pair.centre);
  EXPECT_EQ(pair.centring, Centring::kCadCentroid);
  const Eigen::Vector3d axis = *pair.symmetry_axis, centre = *pair.centre;
  EXPECT_GT(std::abs(axis.z()), 0.999);
  const PairScore turned =
      ScoreEstimate(pair, TurnAbout(axis, 40.0, centre) * pair.ground_truth.front());
  EXPECT_TRUE(turned.success) << "RRE " << turned.rre << " RTE " << turned.rte;
  EXPECT_FALSE(turned.generated_pose_success);
  const PairScore moved = ScoreEstimate(
      pair, TurnAbout(axis, 40.0, Eigen::Vector3d::Zero()) * pair.ground_truth.front());
  EXPECT_FALSE(moved.success);
  EXPECT_GT(moved.rte, 0.1);
}

TEST(BenchProtocols, ADepthFrameIsScoredByItsCentroidNotByTheLeverArm) {
  // A P4 frame is metres of part radii from the camera: a 2-degree turn about
  // the part's own centre moves the transform's translation by the lever arm,
  // yet places the part as well; a slide of 0.1 radius does not.
  const BenchPair pair =
      MakeProtocolPairs(GeneratedPool(1), Request(PairProtocol::kP4, {1})).front();
  ASSERT_TRUE(pair.centre);
  EXPECT_EQ(pair.centring, Centring::kCadCentroid);
  const Eigen::Matrix4d& truth = pair.ground_truth.front();
  const Eigen::Matrix4d turned =
      TurnAbout(Eigen::Vector3d(0.3, 1, -0.2).normalized(), 2.0, *pair.centre) * truth;
  ASSERT_GT((turned.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm(), 0.05)
      << "the frame should be far enough from the camera for the lever arm to show";
  const PairScore s = ScoreEstimate(pair, turned);
  EXPECT_TRUE(s.success) << "RRE " << s.rre << " RTE " << s.rte;
  EXPECT_LT(s.rte, 1e-6);
  Eigen::Matrix4d slid = truth;
  slid(0, 3) += 0.1;
  EXPECT_FALSE(ScoreEstimate(pair, slid).success);
  EXPECT_NEAR(ScoreEstimate(pair, slid).rte, 0.1, 1e-6);
}

TEST(BenchProtocols, BadRequestsThrow) {
  const ShapePool empty;
  EXPECT_THROW(MakeProtocolPairs(empty, Request(PairProtocol::kP1, {1})), Error);
  const ShapePool pool = GeneratedPool(1);
  EXPECT_THROW(MakeProtocolPairs(pool, Request(PairProtocol::kP1, {})), Error);
}

class BenchScoring : public ::testing::Test {
 protected:
  void SetUp() override {
    pair_ = MakeProtocolPairs(GeneratedPool(1), Request(PairProtocol::kP1, {3})).front();
    tree_ = KdTree(pair_.target);
    truth_ = GroundTruthFit(pair_, tree_);
  }
  PairScore Score(const Eigen::Matrix4d& estimate) {
    MethodRun run;
    run.transform = estimate;
    return ScorePair(pair_, tree_, truth_, run, Method::kR3pmGicp);
  }
  BenchPair pair_;
  KdTree tree_;
  TruthFit truth_;
};

TEST_F(BenchScoring, GroundTruthScoresZeroErrorAndSuccess) {
  const PairScore s = Score(pair_.ground_truth.front());
  EXPECT_NEAR(s.rre, 0.0, 1e-3);
  EXPECT_NEAR(s.rte, 0.0, 1e-9);
  EXPECT_TRUE(s.success);
  EXPECT_TRUE(s.symmetric_success);
  EXPECT_DOUBLE_EQ(s.fitness_loose, 1.0);
  EXPECT_DOUBLE_EQ(s.fitness_tight, 1.0);  // P1 is an exact copy
  ASSERT_TRUE(s.inlier_rmse_tight.has_value());
  EXPECT_LT(*s.inlier_rmse_tight, 1e-5);
}

TEST_F(BenchScoring, WrongPoseFailsWithItsError) {
  Eigen::Matrix4d off = pair_.ground_truth.front();
  off.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                              off.topLeftCorner<3, 3>();
  const PairScore s = Score(off);
  EXPECT_NEAR(s.rre, 0.2 * 180.0 / 3.14159265358979323846, 1e-3);
  EXPECT_FALSE(s.success);
  Eigen::Matrix4d shifted = pair_.ground_truth.front();
  shifted(0, 3) += 0.06;
  const PairScore t = Score(shifted);
  EXPECT_NEAR(t.rte, 0.06, 1e-9);
  EXPECT_FALSE(t.success);
}

TEST_F(BenchScoring, ClosestOfSeveralValidPosesAndSymmetryAxis) {
  // A second valid pose (the part turned 180 deg about z): an estimate equal to it succeeds.
  pair_.ground_truth.resize(1);  // the generated pose alone, whatever the part's own symmetry
  Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix4d alternative = turn * pair_.ground_truth.front();
  EXPECT_FALSE(Score(alternative).success);
  pair_.ground_truth.push_back(alternative);
  EXPECT_TRUE(Score(alternative).success);
  pair_.ground_truth.pop_back();
  // With z as the symmetry axis, any turn about it (through the origin) is right in rotation.
  pair_.symmetry_axis = Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(Score(alternative).rre, 0.0, 1e-6);
}

TEST_F(BenchScoring, SummaryOverSeedsAndPairs) {
  std::vector<PairScore> scores;
  for (int seed = 0; seed < 2; ++seed)
    for (int i = 0; i < 3; ++i) {
      PairScore s = Score(pair_.ground_truth.front());
      s.seed_index = seed;
      s.rre = seed == 0 ? 1.0 : 3.0;  // per-seed means 1 and 3: std sqrt(2)
      s.success = seed == 0;
      s.time_ms = 10.0 * (i + 1);
      s.stages = {{"coarse", 5.0 * (i + 1)}};
      scores.push_back(s);
    }
  const MethodSummary m = Summarize(scores, 2);
  EXPECT_EQ(m.pairs, 6);
  EXPECT_DOUBLE_EQ(m.rre_mean, 2.0);
  EXPECT_NEAR(m.rre_std, std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(m.success_rate, 0.5);
  EXPECT_DOUBLE_EQ(m.time_ms_median, 20.0);
  EXPECT_DOUBLE_EQ(m.time_ms_p90, 30.0);
  EXPECT_DOUBLE_EQ(m.stage_ms.at("coarse"), 10.0);
  // The JSON carries the issue's stable keys.
  RunInfo info;
  info.protocol = "p1";
  info.pairs = 6;
  info.seeds = 2;
  const auto j = ToJson(info, {{"r3pm+gicp", m}}, scores);
  for (const char* key :
       {"rre_mean", "rre_std", "rte_mean", "rte_std", "chamfer_mean", "fitness_loose",
        "inlier_rmse_loose", "fitness_tight", "inlier_rmse_tight", "success_rate", "time_ms_median",
        "time_ms_p90", "stage_ms"})
    EXPECT_TRUE(j["methods"]["r3pm+gicp"].contains(key)) << key;
  EXPECT_EQ(j["protocol"], "p1");
  EXPECT_EQ(j["per_pair"].size(), 6u);
}

TEST_F(BenchScoring, AnAmbiguousVerdictHoldsTheTruthWhenEitherOfItsTwoPosesIsRight) {
  Eigen::Matrix4d off = pair_.ground_truth.front();
  off.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                              off.topLeftCorner<3, 3>();
  const auto run = [&](const Eigen::Matrix4d& answer, std::optional<Eigen::Matrix4d> runner_up) {
    MethodRun r;
    r.transform = answer;
    r.runner_up = runner_up;
    r.verdict = "ambiguous";
    PairScore s = ScorePair(pair_, tree_, truth_, r, Method::kR3pmGicp);
    return s;
  };
  const PairScore wrong_first = run(off, pair_.ground_truth.front());
  EXPECT_FALSE(wrong_first.success);
  EXPECT_TRUE(wrong_first.runner_up_success);
  const PairScore both_wrong = run(off, off);
  EXPECT_FALSE(both_wrong.success);
  EXPECT_FALSE(both_wrong.runner_up_success);
  const PairScore alone = run(off, std::nullopt);
  EXPECT_FALSE(alone.runner_up_success);
  PairScore aligned = run(pair_.ground_truth.front(), off);
  aligned.verdict = "aligned";
  // Of three ambiguous verdicts, one holds the truth; the aligned one is not counted.
  const MethodSummary m = Summarize({wrong_first, both_wrong, alone, aligned}, 1);
  EXPECT_DOUBLE_EQ(m.ambiguous, 0.75);
  EXPECT_DOUBLE_EQ(m.ambiguous_truth_returned, 0.25);
}

TEST_F(BenchScoring, PoseSourcesAreSummedPerPairAndAveragedOverThePairs) {
  PairScore a = Score(pair_.ground_truth.front());
  a.verdict = "aligned";
  a.sources = {{.source = "network", .ms = 3.0, .hypotheses = 1},
               {.source = "symmetric-flips", .ms = 6.0, .hypotheses = 4}};
  PairScore b = a;
  b.sources = {{.source = "network", .ms = 5.0, .hypotheses = 1}};
  const MethodSummary m = Summarize({a, b}, 1);
  EXPECT_DOUBLE_EQ(m.source_ms_mean.at("network"), 4.0);
  EXPECT_DOUBLE_EQ(m.source_ms_mean.at("symmetric-flips"), 3.0);  // did not run for b: 0
  EXPECT_DOUBLE_EQ(m.source_hypotheses_mean.at("symmetric-flips"), 2.0);
  RunInfo info;
  info.protocol = "p4";
  const std::string md = ToMarkdown(info, {{"r3pm+gicp", m}});
  EXPECT_NE(md.find("network 4.0 / 1.0; symmetric-flips 3.0 / 2.0;"), std::string::npos) << md;
}

TEST(BenchReport, R3pmIsComparedWithTheFastestBaselineThatReachesItsSuccess) {
  const auto method = [](const std::string& name, double success, double ms) {
    MethodReport r;
    r.method = name;
    r.summary.success_rate = success;
    r.summary.time_ms_median = ms;
    return r;
  };
  // Two baselines reach R3PM's 90 %: the faster of them is the one compared.
  std::vector<MethodReport> run{method("r3pm+gicp", 0.9, 30), method("icp", 0.5, 5),
                                method("open3d-ransac+icp@0.025", 0.95, 60),
                                method("open3d-fgr+icp@0.05", 0.9, 40)};
  std::vector<BaselineComparison> c = CompareWithBaselines(run);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].baseline, "open3d-fgr+icp@0.05");
  EXPECT_TRUE(c[0].baseline_reaches);
  EXPECT_DOUBLE_EQ(c[0].ratio, 30.0 / 40.0);
  // None reaches 99 %: the most successful, whatever its time.
  run[0].summary.success_rate = 0.99;
  c = CompareWithBaselines(run);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].baseline, "open3d-ransac+icp@0.025");
  EXPECT_FALSE(c[0].baseline_reaches);
  EXPECT_DOUBLE_EQ(c[0].ratio, 0.5);
  // In the reports.
  RunInfo info;
  info.protocol = "p1";
  const auto j = ToJson(info, run, {});
  ASSERT_EQ(j["against_best_baseline"].size(), 1u);
  EXPECT_EQ(j["against_best_baseline"][0]["baseline"], "open3d-ransac+icp@0.025");
  EXPECT_NE(ToMarkdown(info, run).find("ratio of medians"), std::string::npos);
  // R3PM alone: nothing to compare.
  EXPECT_TRUE(CompareWithBaselines({run[0]}).empty());
}

TEST(BenchMethods, EveryMethodRegistersAnEasyPairAndFailuresAreScored) {
  ProtocolRequest request = Request(PairProtocol::kP1, {1});
  request.settings.max_rotation_deg = 10;  // inside every method's basin, ICP included
  request.settings.max_translation = 0.05;
  // Part 2000002: distinct enough for FPFH on a voxel grid of 0.05 of the
  // diagonal (fpfh+gicp and open3d); part 2000000 is not.
  const BenchPair pair = MakeProtocolPairs(GeneratedPool(1, 2'000'002), request).front();
  const LoadedModel model = LoadModelOrDefault(R3PM_DEFAULT_MODEL, true);
  const Registrar registrar(model.net);
  MethodSettings settings;
  const PreparedTarget target = PrepareTarget(pair, AllMethods(), model.net.get(), settings);
  const TruthFit truth = GroundTruthFit(pair, target.tree);
  NetWorkspace workspace;
  for (Method m : AllMethods()) {
    const MethodRun run = RunMethod(m, pair, target, registrar, settings, workspace, 7);
    EXPECT_TRUE(run.error.empty()) << ToString(m) << ": " << run.error;
    EXPECT_GT(run.total_ms, 0.0) << ToString(m);
    const PairScore s = ScorePair(pair, target.tree, truth, run, m);
    // A generated part may be symmetric, and a baseline may land on a turned twin:
    // that is right by the Chamfer criterion.
    if (m != Method::kR3pm) {
      EXPECT_TRUE(s.success || s.symmetric_success)
          << ToString(m) << " RRE " << s.rre << " RTE " << s.rte;
    }
  }
  // A method that throws is reported with its error and scored as a failure.
  BenchPair tiny = pair;
  tiny.source = pair.source.leftCols(5);
  const MethodRun failed =
      RunMethod(Method::kGicp, tiny, target, registrar, settings, workspace, 7);
  EXPECT_FALSE(failed.error.empty());
  EXPECT_FALSE(ScorePair(tiny, target.tree, truth, failed, Method::kGicp).success);
  EXPECT_THROW(MethodFromString("ransac"), Error);
}

TEST(BenchMethods, HypothesesRescueAP2ScanWhoseFirstFitIsWrongYetFitsWell) {
  // part-2000009#1 of `--protocol p2 --data generated:2000000:100`: its first fit
  // lays about 95 % of the scan within tau while 37 deg off on some CPUs. What
  // is asserted holds on every target: with every pose source the pair is
  // solved and not rejected; with the network's estimate alone, it is not solved better.
  ShapePool pool{ShapePoolSettings{}};
  pool.AddGeneratedParts(2'000'000, 10);
  // 45 deg and the parts' symmetries as valid poses, as the bench.
  const ProtocolRequest request = Request(PairProtocol::kP2, {1});
  const BenchPair pair = MakeProtocolPairs(pool, request).at(9);
  ASSERT_EQ(pair.name, "part-2000009#1");
  const LoadedModel model = LoadModelOrDefault(R3PM_DEFAULT_MODEL, true);
  const Registrar registrar(model.net);
  MethodSettings settings;
  settings.r3pm.hypotheses.budget_ms = 60000;  // the same on every machine
  const PreparedTarget target = PrepareTarget(pair, {Method::kR3pmGicp}, model.net.get(), settings);
  const TruthFit truth = GroundTruthFit(pair, target.tree);
  NetWorkspace workspace;
  const auto score = [&](uint32_t sources, std::string* verdict = nullptr) {
    settings.r3pm.hypotheses.sources = sources;
    const MethodRun run =
        RunMethod(Method::kR3pmGicp, pair, target, registrar, settings, workspace, PairSeed(0, 9));
    EXPECT_TRUE(run.error.empty()) << run.error;
    if (verdict) *verdict = run.verdict;
    return ScorePair(pair, target.tree, truth, run, Method::kR3pmGicp);
  };
  std::string verdict;
  const PairScore every_source = score(kAllHypothesisSources, &verdict);
  EXPECT_TRUE(every_source.success) << "RRE " << every_source.rre << " RTE " << every_source.rte;
  // A one-sided scan of a near-symmetric part may also fit another placement:
  // aligned or ambiguous, never rejected.
  EXPECT_NE(verdict, "rejected");
  const PairScore network_only = score(SourceBit(HypothesisSource::kNetwork));
  EXPECT_GE(network_only.rre, every_source.rre - 1.0) << "more sources made this pair worse";
}

// The P4 frame `index` of `--protocol p4 --data generated:5000000:200`, its
// target prepared for r3pm+gicp with a budget no machine reaches.
// The frame of the generated part `part` (its seed), as
// `--protocol p4 --data generated:PART:1` makes it.
struct P4Frame {
  explicit P4Frame(uint64_t part) : pool(ShapePoolSettings{}) {
    pool.AddGeneratedParts(part, 1);
    pair = MakeProtocolPairs(pool, Request(PairProtocol::kP4, {1})).at(0);
    settings.r3pm.hypotheses.budget_ms = 60000;  // the same on every machine
    target = PrepareTarget(pair, {Method::kR3pmGicp}, model.net.get(), settings);
  }
  ShapePool pool;
  BenchPair pair;
  LoadedModel model = LoadModelOrDefault(R3PM_DEFAULT_MODEL, true);
  Registrar registrar{model.net};
  MethodSettings settings;
  PreparedTarget target;
  NetWorkspace workspace;
};

TEST(BenchMethods, AFrameOfANearSymmetricPartStopsAmbiguousOnceNoRivalCanLead) {
  // part-5000001#1 of `--protocol p4 --data generated:5000000:200`: the frame
  // sees the part from a side where it and its flip fit alike, both scoring
  // above 1 - margin on the ci build (builds round differently and may find
  // the flip's rival or not). Whatever the build, the early stop gives the
  // verdict that probing every source to the end gives; when that verdict is
  // ambiguous at 1 - margin, it comes with fewer probes.
  P4Frame f(5'000'001);
  ASSERT_EQ(f.pair.name, "part-5000001#1");
  const auto run = [&](bool stop) {
    RegistrationOptions options = f.settings.r3pm;
    options.hypotheses.stop_when_aligned = stop;
    options.seed = PairSeed(0, 1);
    PointCloud scan;
    scan.points = f.pair.source;
    return f.registrar.Register(scan, *f.target.cad, options, &f.workspace);
  };
  const RegistrationResult stopped = run(true);
  const RegistrationResult full = run(false);
  EXPECT_EQ(stopped.verdict.status, full.verdict.status)
      << "stopped " << stopped.verdict.score << " margin " << stopped.verdict.margin << "; full "
      << full.verdict.score << " margin " << full.verdict.margin;
  EXPECT_FALSE(stopped.record.budget_spent);
  EXPECT_LE(stopped.record.hypotheses, full.record.hypotheses);
  if (full.verdict.status == VerdictStatus::kAmbiguous &&
      stopped.verdict.score >= 1.0 - f.settings.r3pm.hypotheses.ambiguity_margin) {
    ASSERT_TRUE(stopped.runner_up.has_value());
    EXPECT_LT(stopped.record.hypotheses, full.record.hypotheses);
    EXPECT_LT(stopped.record.sources.size(), full.record.sources.size());
  }
}

TEST(BenchMethods, AFlipTheCadCallsSymmetricButTheScanTellsApartIsNotReturned) {
  // part-5000000#1 of `--protocol p4 --data generated:5000000:200`: the
  // plate's half turn passes the CAD's symmetry check within its slack, yet the
  // frame sees the feature that tells the two apart (2 % of the scan off the
  // surface under the turn). The answer is the pose the scan explains, not
  // the equivalent nearest the network's estimate.
  P4Frame f(5'000'000);
  ASSERT_EQ(f.pair.name, "part-5000000#1");
  ASSERT_GT(f.target.cad->symmetry.transforms.size(), 1u)
      << "the CAD's check should find the near-symmetry this test is about";
  const TruthFit truth = GroundTruthFit(f.pair, f.target.tree);
  const MethodRun run = RunMethod(Method::kR3pmGicp, f.pair, f.target, f.registrar, f.settings,
                                  f.workspace, PairSeed(0, 0));
  ASSERT_TRUE(run.error.empty()) << run.error;
  const PairScore s = ScorePair(f.pair, f.target.tree, truth, run, Method::kR3pmGicp);
  // The bench counts the half turn right too (the CAD's check says the two are
  // one placement); the answer is the generated pose, which the scan prefers.
  EXPECT_TRUE(s.generated_pose_success) << "RRE " << s.rre << " RTE " << s.rte;
  EXPECT_NE(run.verdict, "rejected");
}

TEST(BenchMethods, OfTwoPlacementsThatTieTheAnswerIsTheOneTheScanLiesCloserOn) {
  // part-5000016#1 of `--protocol p4 --data generated:5000000:200`: the frame
  // sees the part from a side where its half turn also lays the scan within
  // tau of the surface, so both score within the margin; under the half turn
  // the points sit further from it. The truth comes first, whatever the
  // network's estimate was nearer.
  P4Frame f(5'000'016);
  ASSERT_EQ(f.pair.name, "part-5000016#1");
  const TruthFit truth = GroundTruthFit(f.pair, f.target.tree);
  const MethodRun run = RunMethod(Method::kR3pmGicp, f.pair, f.target, f.registrar, f.settings,
                                  f.workspace, PairSeed(0, 0));
  ASSERT_TRUE(run.error.empty()) << run.error;
  const PairScore s = ScorePair(f.pair, f.target.tree, truth, run, Method::kR3pmGicp);
  EXPECT_TRUE(s.success) << "RRE " << s.rre << " RTE " << s.rte << ", verdict " << run.verdict;
  EXPECT_NE(run.verdict, "rejected");
}

// --- P3 manifests -------------------------------------------------------------

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(P3Manifest, StanfordConfConventionIsTheConjugateQuaternion) {
  // q = 90 deg about z, written (qx, qy, qz, qw). R(q)^T maps x to -y.
  const double h = std::sqrt(0.5);
  const Eigen::Matrix4d pose = StanfordConfPose({1, 2, 3}, {0, 0, h, h});
  const Eigen::Vector4d x = pose * Eigen::Vector4d(1, 0, 0, 1);
  EXPECT_NEAR((x.head<3>() - Eigen::Vector3d(1, 1, 3)).norm(), 0.0, 1e-12);
}

TEST(P3Manifest, PairsPutTheScanOnTheCadModel) {
  testing::TempDir dir;
  // The CAD model: a generated part (in mm); the scan: its points in a scanner frame, in cm.
  const ShapePool pool = GeneratedPool(1);
  PointCloud cad;
  cad.points = 50.0f * pool.shapes()[0].surface;
  WritePly(dir / "part.ply", cad);
  const Eigen::Vector3d t(12, -7, 30);
  const Eigen::Vector4d q = Eigen::Vector4d(0.2, -0.4, 0.1, 0.9).normalized();  // qx qy qz qw
  const Eigen::Matrix4d scan_to_cad = StanfordConfPose(t, q);
  PointCloud scan;
  scan.points =
      0.1f * TransformPoints(InverseRigid(scan_to_cad), cad.points.leftCols(800));  // mm -> cm
  WritePly(dir / "scan.ply", scan);
  WriteText(dir / "poses.conf", "camera 0 0 0 0 0 0 1\nbmesh scan.ply " + std::to_string(t.x()) +
                                    " " + std::to_string(t.y()) + " " + std::to_string(t.z()) +
                                    " " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " +
                                    std::to_string(q[2]) + " " + std::to_string(q[3]) + "\n");
  // The scan's pose in cad units (t in mm): poses apply after the unit change.
  WriteText(dir / "m.json", R"({"name": "t", "root": ".", "pairs": [
    {"scan": "scan.ply", "cad": "part.ply", "scan_unit": "cm", "cad_unit": "mm",
     "poses": [{"bun_conf": "poses.conf"}]}]})");
  const Manifest m = ReadManifest(dir / "m.json");
  ASSERT_EQ(m.entries.size(), 1u);
  const auto pairs = MakeP3Pairs(m, {}, {1, 2}, -1);
  ASSERT_EQ(pairs.size(), 2u);
  for (const auto& p : pairs) {
    // Under its ground truth every scan point lies on the CAD model (unit-sphere units).
    const Points aligned = TransformPoints(p.ground_truth.front(), p.source);
    const KdTree tree(p.target);
    double worst = 0;
    for (const auto& n : tree.NearestAll(aligned))
      worst = std::max(worst, std::sqrt(static_cast<double>(n.squared_distance)));
    EXPECT_LT(worst, 1e-3) << p.name;
    EXPECT_GT(p.initial_rotation_deg, 0.0);
  }
  EXPECT_NE(pairs[0].ground_truth.front(), pairs[1].ground_truth.front());
}

TEST(P3Manifest, BadManifestsNameTheProblem) {
  testing::TempDir dir;
  PointCloud c;
  c.points = Points::Random(3, 32);
  WritePly(dir / "a.ply", c);
  auto expect_error = [&](const std::string& json, const std::string& needle) {
    WriteText(dir / "m.json", json);
    try {
      ReadManifest(dir / "m.json");
      ADD_FAILURE() << "accepted: " << json;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("{not json", "not valid JSON");
  expect_error(R"({"name": "x", "pairs": []})", "'pairs'");
  expect_error(R"({"name": "x", "pairs": [{"scan": "a.ply", "cad": "missing.ply", "scan_unit": "mm",
               "cad_unit": "mm", "poses": [{"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]}]})",
               "missing.ply");
  expect_error(R"({"name": "x", "pairs": [{"scan": "a.ply", "cad": "a.ply", "scan_unit": "mm",
               "cad_unit": "mm", "poses": [{"matrix": [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]}]})",
               "not a rigid transform");
  expect_error(R"({"name": "x", "pairs": [{"scan": "a.ply", "cad": "a.ply", "scan_unit": "furlong",
               "cad_unit": "mm", "poses": [{"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]}]})",
               "pairs[0]");
  expect_error(R"({"name": "x", "pairs": [{"scan": "a.ply", "cad": "a.ply", "scan_unit": "mm",
               "cad_unit": "mm", "poses": [{"bun_conf": "a.ply"}]}]})",
               "no 'bmesh a.ply' line");
  expect_error(R"({"name": "x", "root": "nowhere", "pairs": []})", "is not there");
}

// The shipped bunny manifest, checked against the real scans when the development
// data is present: the ground truth puts each scan within a few mm of the reconstruction.
TEST(P3Manifest, StanfordBunnyGroundTruthFitsTheReconstruction) {
  const std::filesystem::path manifest =
      std::filesystem::path(R3PM_SOURCE_DIR) / "bench/manifests/stanford_bunny.json";
  Manifest m;
  try {
    m = ReadManifest(manifest);
  } catch (const Error& e) {
    GTEST_SKIP() << "Stanford bunny data not present: " << e.what();
  }
  ASSERT_EQ(m.entries.size(), 10u);
  const TriangleMesh zipper = ReadMesh(m.entries[0].cad);
  const KdTree tree(zipper.vertices);
  for (const auto& e : m.entries) {
    const PointCloud scan = ReadPointCloud(e.scan);
    Points every20(3, scan.size() / 20);
    for (Eigen::Index i = 0; i < every20.cols(); ++i) every20.col(i) = scan.points.col(20 * i);
    std::vector<float> d;
    for (const auto& n : tree.NearestAll(TransformPoints(e.poses.front(), every20)))
      d.push_back(std::sqrt(n.squared_distance));
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    EXPECT_LT(d[d.size() / 2], 0.002) << e.scan << ": median distance in metres";
  }
}

}  // namespace
}  // namespace r3pm::bench
