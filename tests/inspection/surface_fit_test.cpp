// The fit of a pose to the exact CAD surface before an inspection, on its own
// and inside Registrar::Register.

#include "r3pm/inspection/surface_fit.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "inspection/inspection_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/inspection/inspection.h"
#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/synth/part_defects.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm {
namespace {

using testing::BoxSpanning;
using ::testing::HasSubstr;

// The registration's tolerance on the 100 x 60 x 40 mm block (1 % of its
// diagonal) and the inspection's.
constexpr double kStartTrim = 1.23;
constexpr double kFloorTrim = 0.3;

const TriangleMesh& Block() {
  static const TriangleMesh mesh = BoxSpanning({-50, -30, -20}, {50, 30, 20});
  return mesh;
}

const SurfaceDistance& BlockSurface() {
  static const SurfaceDistance surface(Block());
  return surface;
}

Points Noisy(Points points, double sigma, uint64_t seed) {
  Rng rng(seed);
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    for (int k = 0; k < 3; ++k) points(k, i) += static_cast<float>(rng.Normal(0.0, sigma));
  return points;
}

// A start `mm` and `deg` off the identity, about and along oblique axes.
Eigen::Matrix4d Off(double mm, double deg) {
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  t.topRightCorner<3, 1>() = mm * Eigen::Vector3d(2, -1, 1).normalized();
  return t;
}

double RotationDeg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

// RMS displacement of the points between two poses.
double PoseError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, const Points& points) {
  return std::sqrt((TransformPoints(a, points) - TransformPoints(b, points))
                       .cast<double>()
                       .colwise()
                       .squaredNorm()
                       .mean());
}

SurfaceFitResult Fit(const Points& scan, const Eigen::Matrix4d& start,
                     const SurfaceDistance& surface = BlockSurface(), double scale = 1.0) {
  const SurfaceFitInput input{.scan = scan,
                              .transform = start,
                              .scan_to_cad_scale = scale,
                              .start_trim = kStartTrim / scale,
                              .floor_trim = kFloorTrim / scale,
                              .threads = 2};
  return FitToSurface(input, surface);
}

TEST(SurfaceFitTest, ABlockStartedAMillimetreAndADegreeOffConverges) {
  const Points scan = Noisy(SampleSurfaceUniform(Block(), 60000, 31).points, 0.02, 32);
  const Eigen::Matrix4d start = Off(1.0, 1.0);
  ASSERT_GT(PoseError(start, Eigen::Matrix4d::Identity(), scan), 0.9);
  const SurfaceFitResult r = Fit(scan, start);
  EXPECT_EQ(r.status, SurfaceFitStatus::kRefined);
  EXPECT_TRUE(r.refined);
  EXPECT_LT(PoseError(r.transform, Eigen::Matrix4d::Identity(), scan), 0.02);
  EXPECT_LT(RotationDeg(r.transform, Eigen::Matrix4d::Identity()), 0.02);
  // Rigid to the last bits.
  const Eigen::Matrix3d rotation = r.transform.topLeftCorner<3, 3>();
  EXPECT_LT((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_EQ(r.transform.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  // The evenly spread sample, and what it says at the floor.
  EXPECT_EQ(r.points, 4000);
  EXPECT_GE(r.iterations, 3);
  EXPECT_LE(r.iterations, 30);
  EXPECT_DOUBLE_EQ(r.floor_trim, kFloorTrim);
  EXPECT_GT(r.inliers, 3900);
  EXPECT_LT(r.start_inliers, r.inliers);
  EXPECT_NEAR(r.rms, 0.02, 0.01);  // the noise along the normal
  EXPECT_GT(r.start_rms, r.rms);
}

TEST(SurfaceFitTest, AScanInAnotherUnitIsFittedInTheCadUnit) {
  // The block scanned in centimetres: 1 scan unit is 10 CAD units.
  const Points scan = Noisy(SampleSurfaceUniform(Block(), 20000, 33).points, 0.02, 34) / 10.0f;
  Eigen::Matrix4d start = Off(1.0, 1.0);
  start.topRightCorner<3, 1>() /= 10.0;  // still 1 mm off
  const SurfaceFitResult r = Fit(scan, start, BlockSurface(), 10.0);
  EXPECT_EQ(r.status, SurfaceFitStatus::kRefined);
  EXPECT_LT(PoseError(r.transform, Eigen::Matrix4d::Identity(), scan), 0.002);  // 0.02 mm
  EXPECT_LT(RotationDeg(r.transform, Eigen::Matrix4d::Identity()), 0.02);
  EXPECT_NEAR(r.rms, 0.002, 0.001);
  EXPECT_DOUBLE_EQ(r.floor_trim, 0.03);
}

// Two boxes as one mesh: a block with a 30 x 30 mm pad on its top. The pad's
// top is one sixth of the area that holds the part along z with the block's
// top and bottom; on a lone block the face opposite a shifted face holds
// exactly as much, and no fit could tell which of the two is wrong.
TriangleMesh Combined(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh out;
  out.vertices.resize(3, a.vertices.cols() + b.vertices.cols());
  out.vertices << a.vertices, b.vertices;
  out.faces.resize(3, a.faces.cols() + b.faces.cols());
  out.faces << a.faces, (b.faces.array() + static_cast<int>(a.vertices.cols())).matrix();
  return out;
}

TriangleMesh BlockWithPad(float pad_top) {
  return Combined(Block(), BoxSpanning({-40, -15, 20}, {-10, 15, pad_top}));
}

bool UnderThePad(const Eigen::Vector3f& p) {
  return std::abs(p.z() - 20.0f) < 1e-3f && p.x() > -40 && p.x() < -10 && std::abs(p.y()) < 15;
}

// The acceptance: the pad's top 0.5 mm proud, scanned with 0.02 mm
// noise, the fit started 1 mm and 1 degree off and inspected at its pose.
TEST(SurfaceFitTest, AFaceShiftedOutDoesNotPullTheFitOntoItself) {
  const SurfaceDistance nominal(BlockWithPad(30.0f));
  const PointCloud sample = SampleSurfaceUniform(BlockWithPad(30.5f), 120000, 35);
  // What a scanner sees of the made part: not the faces where the two boxes meet.
  std::vector<Eigen::Index> seen;
  for (Eigen::Index i = 0; i < sample.size(); ++i)
    if (!UnderThePad(sample.points.col(i))) seen.push_back(i);
  Points clean(3, static_cast<Eigen::Index>(seen.size()));
  Points normals(3, clean.cols());
  for (size_t k = 0; k < seen.size(); ++k) {
    clean.col(static_cast<Eigen::Index>(k)) = sample.points.col(seen[k]);
    normals.col(static_cast<Eigen::Index>(k)) = sample.normals.col(seen[k]);
  }
  const Points scan = Noisy(clean, 0.02, 36);
  const SurfaceFitResult r = Fit(scan, Off(1.0, 1.0), nominal);
  ASSERT_EQ(r.status, SurfaceFitStatus::kRefined);
  EXPECT_LT(PoseError(r.transform, Eigen::Matrix4d::Identity(), scan), 0.03);

  auto cad = std::make_shared<CadModel>();
  cad->id = "block-with-pad";
  cad->surface = std::make_shared<const SurfaceDistance>(BlockWithPad(30.0f));
  InspectionSettings settings;
  settings.per_point = true;
  const InspectionInput input{
      .scan = scan, .transform = r.transform, .registration_tolerance = kStartTrim, .threads = 2};
  const InspectionReport report = Inspect(input, *cad, settings);
  uint64_t face = 0, face_out = 0, other = 0, other_out = 0;
  for (Eigen::Index i = 0; i < clean.cols(); ++i) {
    const bool out = std::abs(report.deviations[static_cast<size_t>(i)]) > 0.3f;
    if (normals(2, i) > 0.5f && clean(2, i) > 30.25f) {
      ++face;
      face_out += out;
    } else if (clean(2, i) <= 30.0f) {  // not the pad's sides above the nominal top
      ++other;
      other_out += out;
    }
  }
  ASSERT_GT(face, 3000u);  // 900 of 26 000 mm²
  EXPECT_GE(face_out, face * 95 / 100);
  EXPECT_LE(other_out, other / 100);
}

TEST(SurfaceFitTest, ACloudCadModelKeepsTheStart) {
  const SurfaceDistance cloud(SampleSurfaceUniform(Block(), 20000, 37).points);
  const Points scan = SampleSurfaceUniform(Block(), 5000, 38).points;
  const Eigen::Matrix4d start = Off(1.0, 1.0);
  const SurfaceFitResult r = Fit(scan, start, cloud);
  EXPECT_EQ(r.status, SurfaceFitStatus::kPointSurface);
  EXPECT_STREQ(ToString(r.status), "point-surface");
  EXPECT_FALSE(r.refined);
  EXPECT_EQ(r.transform, start);
  EXPECT_EQ(r.iterations, 0);
}

TEST(SurfaceFitTest, AScanNowhereNearTheSurfaceKeepsTheStart) {
  const Eigen::Matrix4d start = Off(1.0, 1.0);
  // A cloud 10 mm above the block, and scans with nothing to fit.
  Points above = SampleSurfaceUniform(BoxSpanning({-50, -30, 30}, {50, 30, 40}), 5000, 39).points;
  Points nothing(3, 0);
  Points not_finite = Points::Constant(3, 100, std::numeric_limits<float>::quiet_NaN());
  Points few = SampleSurfaceUniform(Block(), 5, 40).points;  // on the surface, but 5
  for (const Points* scan : {&above, &nothing, &not_finite, &few}) {
    SurfaceFitResult r;
    ASSERT_NO_THROW(r = Fit(*scan, start));
    EXPECT_EQ(r.status, SurfaceFitStatus::kTooFewInliers);
    EXPECT_STREQ(ToString(r.status), "too-few-inliers");
    EXPECT_FALSE(r.refined);
    EXPECT_EQ(r.transform, start);
  }
  // Clutter around a scan of the part does not stop it.
  Points part = Noisy(SampleSurfaceUniform(Block(), 8000, 41).points, 0.02, 42);
  Points cluttered(3, part.cols() + above.cols());
  cluttered << part, above;
  const SurfaceFitResult r = Fit(cluttered, start);
  EXPECT_EQ(r.status, SurfaceFitStatus::kRefined);
  EXPECT_LT(PoseError(r.transform, Eigen::Matrix4d::Identity(), part), 0.03);
}

// A lone block with its top 0.5 mm proud, started where its bottom and sides
// fit exactly: the top holds the part along z as much as the bottom does, so
// the fit, which sees both within the first trim, splits the difference and
// keeps both within the floor, 0.25 mm off. That fits worse at the floor than
// the start did (a quarter of the points 0.5 mm off, the rest on): the start
// is kept.
TEST(SurfaceFitTest, AFitThatEndsWorseThanItsStartKeepsTheStart) {
  TriangleMesh proud = Block();
  for (Eigen::Index v = 0; v < proud.vertices.cols(); ++v)
    if (proud.vertices(2, v) == 20.0f) proud.vertices(2, v) = 20.5f;
  const Points scan = Noisy(SampleSurfaceUniform(proud, 40000, 43).points, 0.02, 44);
  const Eigen::Matrix4d start = Eigen::Matrix4d::Identity();
  const SurfaceFitResult r = Fit(scan, start);
  EXPECT_EQ(r.status, SurfaceFitStatus::kNotBetter);
  EXPECT_STREQ(ToString(r.status), "not-better");
  EXPECT_FALSE(r.refined);
  EXPECT_EQ(r.transform, start);
  EXPECT_GT(r.iterations, 0);
  EXPECT_EQ(r.inliers, r.start_inliers);
  EXPECT_EQ(r.rms, r.start_rms);
  // The rest of the block within the floor at the start: 6000 of 24 800 mm² out.
  EXPECT_NEAR(static_cast<double>(r.start_inliers) / static_cast<double>(r.points), 0.76, 0.03);
}

TEST(SurfaceFitTest, TheSampleIsTheSameWhateverTheScanOrder) {
  const Points scan = Noisy(SampleSurfaceUniform(Block(), 30000, 45).points, 0.02, 46);
  const Points reversed = scan.rowwise().reverse();
  const SurfaceFitResult a = Fit(scan, Off(1.0, 1.0));
  const SurfaceFitResult b = Fit(scan, Off(1.0, 1.0));
  EXPECT_EQ(a.transform, b.transform);  // deterministic, whatever the threads
  EXPECT_EQ(a.iterations, b.iterations);
  const SurfaceFitResult c = Fit(reversed, Off(1.0, 1.0));
  EXPECT_LT(PoseError(a.transform, c.transform, scan), 1e-3);
}

Error FitError(const SurfaceFitInput& input, const SurfaceFitSettings& settings = {}) {
  try {
    FitToSurface(input, BlockSurface(), settings);
  } catch (const Error& e) {
    return e;
  }
  return Error(ErrorCode::kInternal, "no error");
}

TEST(SurfaceFitTest, BadInputIsRefusedByName) {
  const Points scan = SampleSurfaceUniform(Block(), 100, 47).points;
  const Eigen::Matrix4d identity = Eigen::Matrix4d::Identity();
  const SurfaceFitInput good{
      .scan = scan, .transform = identity, .start_trim = kStartTrim, .floor_trim = kFloorTrim};
  EXPECT_NO_THROW(FitToSurface(good, BlockSurface()));
  const auto expect = [](const Error& e, const std::string& what) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what));
  };
  Eigen::Matrix4d scaled = identity;
  scaled(0, 0) = 2;
  Eigen::Matrix4d mirrored = identity;
  mirrored(2, 2) = -1;
  Eigen::Matrix4d nan = identity;
  nan(0, 3) = std::numeric_limits<double>::quiet_NaN();
  const auto with_transform = [&](const Eigen::Matrix4d& t) {
    return SurfaceFitInput{
        .scan = scan, .transform = t, .start_trim = kStartTrim, .floor_trim = kFloorTrim};
  };
  expect(FitError(with_transform(scaled)), "surface fit: the transform is not rigid");
  expect(FitError(with_transform(mirrored)), "not rigid");
  expect(FitError(with_transform(nan)), "non-finite");
  {
    SurfaceFitInput bad = good;
    bad.scan_to_cad_scale = 0;
    expect(FitError(bad), "scan_to_cad_scale must be positive");
  }
  {
    SurfaceFitInput bad = good;
    bad.start_trim = 0;
    expect(FitError(bad), "start trim");
  }
  {
    SurfaceFitInput bad = good;
    bad.floor_trim = std::numeric_limits<double>::infinity();
    expect(FitError(bad), "floor trim");
  }
  SurfaceFitSettings settings;
  settings.max_points = 5;
  expect(FitError(good, settings), "max_points must be at least 6, got 5");
  settings = {};
  settings.max_iterations = 0;
  expect(FitError(good, settings), "max_iterations");
  settings = {};
  settings.iterations_per_trim = 0;
  expect(FitError(good, settings), "iterations_per_trim");
  settings = {};
  settings.min_inlier_share = 1.5;
  expect(FitError(good, settings), "min_inlier_share must lie in [0, 1], got 1.5");
  settings = {};
  settings.convergence = -1;
  expect(FitError(good, settings), "convergence");
}

// Inside the Registrar: a station's scan of a procedural part from above
// (bench/inspection_check.cpp's), registered from a start 2 mm and 2 degrees
// off with the start as the only pose source, so that only the fine stage and
// the surface fit move it.
class RegistrarSurfaceFitTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    part_ = new DefectivePart(MakeDefectivePart(PartDefect::kNone, 9000000));
    CadLibrarySettings settings;
    settings.threads = 2;
    cad_ = CadLibrary::BuildModel("part", part_->nominal, nullptr, settings);
    ScanSettings scan;
    scan.view_directions = {Eigen::Vector3f(0.5f, 0.0f, 0.8f), Eigen::Vector3f(-0.3f, 0.5f, 0.8f),
                            Eigen::Vector3f(-0.3f, -0.5f, 0.8f)};
    scan.image_width = 240;
    scan.image_height = 180;
    scan.noise_sigma = 0.05 / MeasureMeshExtent(part_->nominal).radius;  // 0.05 mm
    const PointCloud in_part_frame = SimulateScan(part_->nominal, scan, 48);
    // Part frame -> scan frame; the truth maps the scan back.
    const Eigen::Matrix4d pose = Pose(25.0, {12.0, -7.0, 30.0});
    truth_ = InverseRigid(pose);
    scan_ = new PointCloud;
    scan_->points = TransformPoints(pose, in_part_frame.points);
  }
  static void TearDownTestSuite() {
    delete part_;
    delete scan_;
    cad_.reset();
  }

  static Eigen::Matrix4d Pose(double deg, const Eigen::Vector3d& translation) {
    Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
    t.topLeftCorner<3, 3>() =
        Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, Eigen::Vector3d(1, -2, 2).normalized())
            .toRotationMatrix();
    t.topRightCorner<3, 1>() = translation;
    return t;
  }

  static RegistrationOptions Options() {
    RegistrationOptions options;
    options.coarse = CoarseMethod::kNone;
    options.initial_guess = Pose(2.0, {1.2, -1.2, 1.0}) * truth_;
    options.hypotheses.sources = 0;
    options.threads = 2;
    return options;
  }

  static DefectivePart* part_;
  static std::shared_ptr<const CadModel> cad_;
  static PointCloud* scan_;
  static Eigen::Matrix4d truth_;
};
DefectivePart* RegistrarSurfaceFitTest::part_ = nullptr;
std::shared_ptr<const CadModel> RegistrarSurfaceFitTest::cad_;
PointCloud* RegistrarSurfaceFitTest::scan_ = nullptr;
Eigen::Matrix4d RegistrarSurfaceFitTest::truth_ = Eigen::Matrix4d::Identity();

TEST_F(RegistrarSurfaceFitTest, InspectingFitsThePoseToTheSurfaceFirst) {
  const Registrar registrar(nullptr);
  const RegistrationResult plain = registrar.Register(*scan_, *cad_, Options());
  RegistrationOptions options = Options();
  options.inspection = InspectionSettings{};
  const RegistrationResult inspected = registrar.Register(*scan_, *cad_, options);
  EXPECT_FALSE(plain.surface_fit.has_value());
  ASSERT_TRUE(inspected.surface_fit.has_value());
  const SurfaceFitResult& fit = *inspected.surface_fit;
  EXPECT_EQ(fit.status, SurfaceFitStatus::kRefined);
  // The floor: the inspection's default tolerance (the noise is 0.05 mm).
  EXPECT_DOUBLE_EQ(fit.floor_trim, 0.3);
  EXPECT_EQ(inspected.transform, fit.transform);

  const double plain_error = PoseError(plain.transform, truth_, scan_->points);
  const double fitted_error = PoseError(inspected.transform, truth_, scan_->points);
  EXPECT_LT(fitted_error, 0.05) << "fine stage alone: " << plain_error << " mm";
  EXPECT_LT(fitted_error, 0.5 * plain_error);
  EXPECT_LT(RotationDeg(inspected.transform, truth_), RotationDeg(plain.transform, truth_));
  // The quality figures and the inspection describe the fitted pose.
  EXPECT_GE(inspected.quality.fitness, plain.quality.fitness);
  ASSERT_TRUE(inspected.inspection.has_value());
  EXPECT_LE(inspected.inspection->out_of_tolerance,
            inspected.inspection->inspected / 200);  // 0.5 %
  EXPECT_GT(inspected.times.inspect_ms, 0.0);
}

}  // namespace
}  // namespace r3pm
