// r3pm-bench's Open3D baselines: each registers an easy pair from a 45 degree
// misalignment, the same for a seed, with its stages timed.

#include <gtest/gtest.h>

#include "bench/bench_pair.h"
#include "bench/methods.h"
#include "bench/scoring.h"
#include "r3pm/pipeline/model_loading.h"

namespace r3pm::bench {
namespace {

constexpr Method kOpen3dMethods[] = {Method::kOpen3dRansac050, Method::kOpen3dRansac025,
                                     Method::kOpen3dFgr050, Method::kOpen3dFgr025};

// Part 2000002 (coarse, quick to build): every method here is within 0.2 deg of
// it; part 2000000 is too uniform for FPFH at the coarser voxel.
BenchPair EasyPair() {
  ShapePoolSettings s;
  s.part_resolution = 24;
  ShapePool pool(s);
  pool.AddGeneratedParts(2'000'002, 1);
  ProtocolRequest request;
  request.settings = ProtocolSettings(PairProtocol::kP1);  // a clean copy, turned up to 45 deg
  request.seeds = {1};
  return MakeProtocolPairs(pool, request).front();
}

TEST(Open3dBaselines, EachRegistersAnEasyPairTheSameForASeed) {
  const BenchPair pair = EasyPair();
  const LoadedModel model = LoadModelOrDefault(R3PM_DEFAULT_MODEL, true);
  const Registrar registrar(model.net);
  NetWorkspace workspace;
  const MethodSettings settings;
  const std::vector<Method> methods(std::begin(kOpen3dMethods), std::end(kOpen3dMethods));
  const PreparedTarget target = PrepareTarget(pair, methods, nullptr, settings);
  EXPECT_EQ(target.open3d.size(), 2u) << "one target per voxel, shared by RANSAC and FGR";
  EXPECT_GT(target.open3d.at(0.025)->points(), target.open3d.at(0.05)->points());
  const TruthFit truth = GroundTruthFit(pair, target.tree);
  for (const Method m : methods) {
    const MethodRun run = RunMethod(m, pair, target, registrar, settings, workspace, 7);
    ASSERT_TRUE(run.error.empty()) << ToString(m) << ": " << run.error;
    const PairScore s = ScorePair(pair, target.tree, truth, run, m);
    EXPECT_LT(s.rre, 3.0) << ToString(m);
    EXPECT_LT(s.rte, 0.03) << ToString(m);
    ASSERT_EQ(run.stages.size(), 3u);
    EXPECT_EQ(run.stages[0].stage, "features");
    EXPECT_EQ(run.stages[1].stage, "global");
    EXPECT_EQ(run.stages[2].stage, "icp");
    EXPECT_GT(run.total_ms, 0.0);
    const MethodRun again = RunMethod(m, pair, target, registrar, settings, workspace, 7);
    EXPECT_EQ(again.transform, run.transform) << ToString(m) << " is not reproducible";
    EXPECT_EQ(MethodFromString(ToString(m)), m);
  }
  // Too few points is the method's error, scored as a failure.
  BenchPair tiny = pair;
  tiny.source = pair.source.leftCols(2);
  const MethodRun failed =
      RunMethod(Method::kOpen3dFgr050, tiny, target, registrar, settings, workspace, 7);
  EXPECT_FALSE(failed.error.empty());
}

}  // namespace
}  // namespace r3pm::bench
