#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "r3pm/common/random.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/refine/fine_registration.h"
#include "r3pm/synth/scan_simulator.h"
#include "refine/refine_fixtures.h"

namespace r3pm {
namespace {

using testing::Pose;
using testing::RotationErrorDeg;
using testing::Transform;
using testing::TranslationError;

// Target and source are different samples of the same part; the source is moved by
// a large pose, so the answer is that pose's inverse and the initial guess misses
// it by `perturbation`.
struct Problem {
  Points target;
  Points source;
  Eigen::Matrix4f truth;    // source -> target
  Eigen::Matrix4f initial;  // truth perturbed
};

Problem MakeProblem(const Eigen::Matrix4f& perturbation, uint64_t seed = 1) {
  const TriangleMesh part = testing::AsymmetricPart();
  Problem p;
  p.target = SampleSurfaceUniform(part, 3000, seed).points;
  const Eigen::Matrix4f scan_pose = Pose(70.0, {0.3, -1.0, 0.5}, {0.4, -0.2, 0.1});
  p.source = Transform(scan_pose, SampleSurfaceUniform(part, 1500, seed + 100).points);
  p.truth = scan_pose.inverse();
  p.initial = perturbation * p.truth;
  return p;
}

const Eigen::Matrix4f kTenDegrees = Pose(10.0, {1.0, 2.0, -1.0}, {0.03, -0.03, 0.028});  // 0.05

// Both ways of minimising GICP's cost: PCL's BFGS passes and the Gauss-Newton steps.
const GicpSolver kSolvers[] = {GicpSolver::kBfgs, GicpSolver::kGaussNewton};

const char* Name(GicpSolver solver) {
  return solver == GicpSolver::kBfgs ? "bfgs" : "gauss-newton";
}

TEST(FineRegistration, GicpConvergesFromTenDegreesAndFiveHundredths) {
  const Problem p = MakeProblem(kTenDegrees);
  ASSERT_NEAR(RotationErrorDeg(p.truth, p.initial), 10.0, 1e-3);
  FineSettings settings;  // the defaults the pipeline uses
  const auto target = FineTarget::Build(p.target, settings);
  for (const GicpSolver solver : kSolvers) {
    settings.gicp_solver = solver;
    const FineResult result = RefineAlignment(p.source, *target, p.initial, settings);
    EXPECT_TRUE(result.converged) << Name(solver) << ", " << result.iterations << " iterations";
    EXPECT_GT(result.iterations, 0);
    EXPECT_LT(RotationErrorDeg(p.truth, result.transform), 0.5) << Name(solver);
    EXPECT_LT(TranslationError(p.truth, result.transform), 0.01) << Name(solver);
    EXPECT_LT(result.mean_squared_error, 1e-3) << Name(solver);
  }
}

TEST(FineRegistration, GicpAlignsASimulatedPartialNoisyScan) {
  const TriangleMesh part = testing::AsymmetricPart();
  ScanSettings scan;
  scan.viewpoints = 2;
  scan.line_step = 2;
  scan.noise_sigma = 0.003;
  scan.keep_min = scan.keep_max = 0.7;
  scan.outlier_fraction = 0.02;
  scan.target_points = 1500;
  const Eigen::Matrix4f scan_pose = Pose(-40.0, {1.0, 1.0, 0.2}, {-0.3, 0.2, 0.5});
  const Points source = Transform(scan_pose, SimulateScan(part, scan, 21).points);
  const Eigen::Matrix4f truth = scan_pose.inverse();
  FineSettings settings;
  const auto target = FineTarget::Build(SampleSurfaceUniform(part, 3000, 22).points, settings);
  for (const GicpSolver solver : kSolvers) {
    settings.gicp_solver = solver;
    const FineResult result = RefineAlignment(source, *target, kTenDegrees * truth, settings);
    EXPECT_LT(RotationErrorDeg(truth, result.transform), 1.0) << Name(solver);
    EXPECT_LT(TranslationError(truth, result.transform), 0.02) << Name(solver);
  }
}

// The Gauss-Newton steps minimise the same cost as PCL's passes: from the same
// starts both end at the same pose, within the scan's own uncertainty.
TEST(FineRegistration, GaussNewtonStepsEndWherePclsBfgsEnds) {
  const Problem p = MakeProblem(kTenDegrees);
  FineSettings bfgs;
  bfgs.gicp_solver = GicpSolver::kBfgs;
  const auto target = FineTarget::Build(p.target, bfgs);
  const auto source = FineSource::Build(p.source, bfgs);
  FineSettings gauss_newton = bfgs;
  gauss_newton.gicp_solver = GicpSolver::kGaussNewton;
  const Eigen::Matrix4f starts[] = {p.initial,
                                    Pose(6.0, {0.0, 1.0, 1.0}, {0.02, 0.0, -0.01}) * p.truth,
                                    Pose(-8.0, {1.0, 0.0, 0.3}, {-0.03, 0.02, 0.0}) * p.truth};
  for (const Eigen::Matrix4f& start : starts) {
    const FineResult a = RefineAlignment(*source, *target, start, bfgs);
    const FineResult b = RefineAlignment(*source, *target, start, gauss_newton);
    EXPECT_LT(RotationErrorDeg(a.transform, b.transform), 0.3);
    EXPECT_LT(TranslationError(a.transform, b.transform), 0.005);
    EXPECT_NEAR(b.mean_squared_error, a.mean_squared_error, 0.2 * a.mean_squared_error);
  }
}

// The target's correspondence grid serves only its own distance; at another
// the KD-tree answers, and the two find the same correspondences.
TEST(FineRegistration, GaussNewtonStepsFindTheSameCorrespondencesByGridAndByTree) {
  const Problem p = MakeProblem(kTenDegrees);
  FineSettings settings;
  FineSettings other = settings;
  other.max_correspondence_distance = 1.5 * settings.max_correspondence_distance;
  const auto by_grid = FineTarget::Build(p.target, settings);
  const auto by_tree = FineTarget::Build(p.target, other);
  ASSERT_EQ(by_grid->grid().radius(), static_cast<float>(settings.max_correspondence_distance));
  ASSERT_GT(by_grid->grid().entries(), 0u);
  // A distance too wide for a grid leaves the tree to answer; the target still builds.
  FineSettings wide = settings;
  wide.max_correspondence_distance = 1e4;
  EXPECT_EQ(FineTarget::Build(p.target, wide)->grid().entries(), 0u);
  const auto source = FineSource::Build(p.source, settings);
  for (const Eigen::Matrix4f& start :
       {p.initial, Eigen::Matrix4f(Pose(6.0, {0.0, 1.0, 1.0}, {0.02, 0.0, -0.01}) * p.truth)}) {
    const FineResult a = RefineAlignment(*source, *by_grid, start, settings);
    const FineResult b = RefineAlignment(*source, *by_tree, start, settings);
    EXPECT_LT(RotationErrorDeg(a.transform, b.transform), 1e-3);
    EXPECT_LT(TranslationError(a.transform, b.transform), 1e-5);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_NEAR(a.mean_squared_error, b.mean_squared_error, 1e-6 * a.mean_squared_error);
    EXPECT_LT(RotationErrorDeg(p.truth, a.transform), 1.0);
  }
}

// The retry refines one scan from many starts: a prepared source must give what a
// fresh one gives, bit for bit, run after run, for GICP and ICP.
TEST(FineRegistration, PreparedSourceMatchesAFreshOneExactly) {
  const Problem p = MakeProblem(kTenDegrees);
  for (FineMethod method : {FineMethod::kGicp, FineMethod::kIcp}) {
    FineSettings settings;
    settings.method = method;
    const auto target = FineTarget::Build(p.target, settings);
    const auto source = FineSource::Build(p.source, settings);
    const Eigen::Matrix4f near = Pose(4.0, {0.0, 1.0, 1.0}, {0.02, 0.0, -0.01}) * p.truth;
    for (const Eigen::Matrix4f& start : {p.initial, near}) {
      const FineResult fresh = RefineAlignment(p.source, *target, start, settings);
      const FineResult prepared = RefineAlignment(*source, *target, start, settings);
      EXPECT_EQ(prepared.transform, fresh.transform) << ToString(method);
      EXPECT_EQ(prepared.iterations, fresh.iterations);
      EXPECT_EQ(prepared.mean_squared_error, fresh.mean_squared_error);
      EXPECT_LT(RotationErrorDeg(p.truth, prepared.transform), 1.0) << ToString(method);
    }
  }
}

// Points far beyond the correspondence distance take no part: a scan with a
// cluster of them far off refines exactly as the scan without them.
TEST(FineRegistration, PointsBeyondTheCorrespondenceDistanceDoNotMoveTheResult) {
  const Problem p = MakeProblem(kTenDegrees);
  FineSettings settings;
  const auto target = FineTarget::Build(p.target, settings);
  Points with_far(3, p.source.cols() + 40);
  with_far.leftCols(p.source.cols()) = p.source;
  Rng rng(7);
  for (Eigen::Index i = p.source.cols(); i < with_far.cols(); ++i)
    with_far.col(i) = Eigen::Vector3f(40.0f + static_cast<float>(rng.Uniform(-0.2, 0.2)),
                                      -30.0f + static_cast<float>(rng.Uniform(-0.2, 0.2)),
                                      25.0f + static_cast<float>(rng.Uniform(-0.2, 0.2)));
  for (const auto& [method, solver] : {std::pair{FineMethod::kGicp, GicpSolver::kBfgs},
                                       std::pair{FineMethod::kGicp, GicpSolver::kGaussNewton},
                                       std::pair{FineMethod::kIcp, GicpSolver::kBfgs}}) {
    settings.method = method;
    settings.gicp_solver = solver;
    const std::string what = std::string(ToString(method)) + " " + Name(solver);
    const FineResult clean = RefineAlignment(p.source, *target, p.initial, settings);
    const FineResult far = RefineAlignment(with_far, *target, p.initial, settings);
    EXPECT_LT(RotationErrorDeg(clean.transform, far.transform), 1e-3) << what;
    EXPECT_LT(TranslationError(clean.transform, far.transform), 1e-5) << what;
    EXPECT_EQ(clean.iterations, far.iterations) << what;
    EXPECT_NEAR(clean.mean_squared_error, far.mean_squared_error, 1e-9) << what;
    EXPECT_LT(RotationErrorDeg(p.truth, far.transform), 1.0) << what;
  }
}

TEST(FineRegistration, IcpConvergesFromAFewDegrees) {
  const Problem p = MakeProblem(Pose(4.0, {-1.0, 0.5, 2.0}, {0.01, 0.015, -0.01}));
  FineSettings settings;
  settings.method = FineMethod::kIcp;
  settings.max_iterations = 100;
  const auto target = FineTarget::Build(p.target, settings);
  const FineResult result = RefineAlignment(p.source, *target, p.initial, settings);
  EXPECT_LT(RotationErrorDeg(p.truth, result.transform), 0.5);
  EXPECT_LT(TranslationError(p.truth, result.transform), 0.01);
  EXPECT_TRUE(result.converged) << result.iterations << " iterations";
  EXPECT_GT(result.iterations, 0);
}

TEST(FineRegistration, NoneReturnsTheInitialGuess) {
  const Problem p = MakeProblem(kTenDegrees);
  FineSettings settings;
  const auto target = FineTarget::Build(p.target, settings);
  settings.method = FineMethod::kNone;
  const FineResult result = RefineAlignment(p.source, *target, p.initial, settings);
  EXPECT_EQ(result.transform, p.initial);
  EXPECT_EQ(result.iterations, 0);
}

TEST(FineRegistration, ConcurrentCallsOnOneTargetMatchSequentialOnes) {
  const Problem p = MakeProblem(Eigen::Matrix4f::Identity());
  const FineSettings settings;
  const auto target = FineTarget::Build(p.target, settings);
  std::vector<Eigen::Matrix4f> initials;
  std::vector<FineSettings> requests;
  for (int i = 0; i < 4; ++i) {  // one request per thread, both methods
    initials.push_back(Pose(3.0 + 2 * i, {1.0, -0.5 * i, 1.0}, {0.01 * i, 0.01, -0.008 * i}) *
                       p.truth);
    FineSettings s = settings;
    s.method = i % 2 == 0 ? FineMethod::kGicp : FineMethod::kIcp;
    s.gicp_solver = i == 2 ? GicpSolver::kGaussNewton : GicpSolver::kBfgs;
    requests.push_back(s);
  }
  std::vector<FineResult> sequential;
  for (size_t i = 0; i < initials.size(); ++i)
    sequential.push_back(RefineAlignment(p.source, *target, initials[i], requests[i]));

  std::vector<FineResult> concurrent(initials.size());
  std::vector<std::thread> threads;
  for (size_t i = 0; i < initials.size(); ++i)
    threads.emplace_back(
        [&, i] { concurrent[i] = RefineAlignment(p.source, *target, initials[i], requests[i]); });
  for (auto& thread : threads) thread.join();

  for (size_t i = 0; i < initials.size(); ++i) {
    EXPECT_EQ(concurrent[i].transform, sequential[i].transform) << "request " << i;
    EXPECT_EQ(concurrent[i].iterations, sequential[i].iterations) << "request " << i;
    EXPECT_EQ(concurrent[i].mean_squared_error, sequential[i].mean_squared_error);
  }
}

TEST(FineRegistration, OutOfReachGuessFailsQuietlyWithoutConverging) {
  const Problem p = MakeProblem(Eigen::Matrix4f::Identity());
  FineSettings settings;
  const auto target = FineTarget::Build(p.target, settings);
  const Eigen::Matrix4f far = Pose(0.0, {0, 0, 1}, {10.0, 0.0, 0.0}) * p.truth;
  for (const auto& [method, solver] : {std::pair{FineMethod::kGicp, GicpSolver::kBfgs},
                                       std::pair{FineMethod::kGicp, GicpSolver::kGaussNewton},
                                       std::pair{FineMethod::kIcp, GicpSolver::kBfgs}}) {
    settings.method = method;
    settings.gicp_solver = solver;
    ::testing::internal::CaptureStderr();
    ::testing::internal::CaptureStdout();
    const FineResult result = RefineAlignment(p.source, *target, far, settings);
    const std::string err = ::testing::internal::GetCapturedStderr();
    const std::string out = ::testing::internal::GetCapturedStdout();
    EXPECT_FALSE(result.converged) << ToString(method) << " " << Name(solver);
    EXPECT_TRUE(result.transform.allFinite());
    EXPECT_EQ(result.mean_squared_error, std::numeric_limits<double>::infinity());
    EXPECT_EQ(err, "") << ToString(method) << " " << Name(solver);
    EXPECT_EQ(out, "") << ToString(method) << " " << Name(solver);
  }
}

TEST(FineMethod, NamesRoundTrip) {
  for (const FineMethod method : {FineMethod::kNone, FineMethod::kGicp, FineMethod::kIcp})
    EXPECT_EQ(FineMethodFromString(ToString(method)), method);
}

}  // namespace
}  // namespace r3pm
