#include "r3pm/inspection/inspection.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "inspection/inspection_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/common/units.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/inspection/colour_map.h"
#include "r3pm/pipeline/cad_library.h"

namespace r3pm {
namespace {

using testing::BoxSpanning;
using ::testing::HasSubstr;

// A 100 x 60 x 40 mm block around the origin.
const TriangleMesh& Block() {
  static const TriangleMesh mesh = BoxSpanning({-50, -30, -20}, {50, 30, 20});
  return mesh;
}

// What Inspect reads of a CAD model, without the rest of a library build: the
// surface and an area-uniform sample as dense as the library's (one per 0.4 mm²).
std::shared_ptr<const CadModel> ModelOf(const TriangleMesh& mesh,
                                        LengthUnit unit = LengthUnit::kMillimetre) {
  auto cad = std::make_shared<CadModel>();
  cad->id = "block";
  cad->unit = unit;
  cad->surface = std::make_shared<const SurfaceDistance>(mesh);
  cad->evaluation_points = SampleSurfaceUniform(mesh, 60000, 77).points;
  return cad;
}

const CadModel& BlockModel() {
  static const std::shared_ptr<const CadModel> cad = ModelOf(Block());
  return *cad;
}

// Points on the surface moved by `offset` along their face's outward normal.
Points OffsetSample(const TriangleMesh& mesh, Eigen::Index n, double offset, uint64_t seed) {
  const PointCloud sample = SampleSurfaceUniform(mesh, n, seed);
  return sample.points + static_cast<float>(offset) * sample.normals;
}

const Eigen::Matrix4d kIdentity = Eigen::Matrix4d::Identity();

InspectionReport InspectAtIdentity(const Points& scan, const CadModel& cad,
                                   const InspectionSettings& settings = {},
                                   double scan_to_cad_scale = 1.0, double tolerance = 0.5) {
  const InspectionInput input{.scan = scan,
                              .transform = kIdentity,
                              .scan_to_cad_scale = scan_to_cad_scale,
                              .registration_tolerance = tolerance,
                              .threads = 2};
  return Inspect(input, cad, settings);
}

TEST(InspectionTest, ASampleOfTheSurfaceItselfDeviatesByNothingAndCoversIt) {
  const Points scan = OffsetSample(Block(), 100000, 0.0, 1);
  const InspectionReport r = InspectAtIdentity(scan, BlockModel());
  EXPECT_EQ(r.reference, SurfaceKind::kMesh);
  EXPECT_EQ(r.inspected, 100000u);
  EXPECT_EQ(r.unrelated, 0u);
  EXPECT_LT(std::abs(r.deviation.mean), 1e-5);
  EXPECT_LT(r.deviation.max, 1e-4);
  EXPECT_GT(r.deviation.min, -1e-4);
  EXPECT_LT(r.deviation.std, 1e-4);
  // The defaults: 0.1, 0.3, 1.0 mm bands, 0.3 mm tolerance, 3 x the widest band.
  ASSERT_EQ(r.bands.size(), 3u);
  EXPECT_DOUBLE_EQ(r.bands[0].limit, 0.1);
  EXPECT_DOUBLE_EQ(r.bands[1].limit, 0.3);
  EXPECT_DOUBLE_EQ(r.bands[2].limit, 1.0);
  for (const BandShare& band : r.bands) {
    EXPECT_EQ(band.points, 100000u);
    EXPECT_DOUBLE_EQ(band.share, 1.0);
  }
  EXPECT_DOUBLE_EQ(r.tolerance, 0.3);
  EXPECT_EQ(r.out_of_tolerance, 0u);
  EXPECT_DOUBLE_EQ(r.max_deviation, 3.0);
  // Spacing: the median nearest neighbour of 100k random points on 24800 mm²
  // (about 0.25 mm), added to the registration's tolerance.
  EXPECT_GT(r.coverage_radius, 0.5 + 0.1);
  EXPECT_LT(r.coverage_radius, 0.5 + 0.5);
  EXPECT_GT(r.coverage, 0.98);
  EXPECT_LE(r.coverage, 1.0);
  EXPECT_TRUE(r.deviations.empty()) << "per_point is off by default";
}

TEST(InspectionTest, CoverageIsTheShareOfTheSurfaceTheScanSaw) {
  // Only the half x > 0: half the block's area, plus the rim within the radius.
  const Points full = OffsetSample(Block(), 100000, 0.0, 2);
  std::vector<Eigen::Index> half;
  for (Eigen::Index i = 0; i < full.cols(); ++i)
    if (full(0, i) > 0) half.push_back(i);
  const InspectionReport r = InspectAtIdentity(full(Eigen::all, half), BlockModel());
  EXPECT_GT(r.coverage, 0.47);
  EXPECT_LT(r.coverage, 0.55);
  // A scan of the top face alone (6000 of 24800 mm²).
  std::vector<Eigen::Index> top;
  for (Eigen::Index i = 0; i < full.cols(); ++i)
    if (full(2, i) > 19.99f) top.push_back(i);
  const InspectionReport t = InspectAtIdentity(full(Eigen::all, top), BlockModel());
  EXPECT_GT(t.coverage, 6000.0 / 24800 - 0.02);
  EXPECT_LT(t.coverage, 6000.0 / 24800 + 0.03);
}

TEST(InspectionTest, AScanOffsetAlongTheNormalsDeviatesByTheOffset) {
  const InspectionReport out =
      InspectAtIdentity(OffsetSample(Block(), 50000, 0.2, 3), BlockModel());
  EXPECT_NEAR(out.deviation.mean, 0.2, 1e-4);
  EXPECT_NEAR(out.deviation.p50, 0.2, 1e-4);
  EXPECT_NEAR(out.deviation.p99, 0.2, 1e-4);
  EXPECT_LT(out.deviation.std, 1e-4);
  EXPECT_LT(out.bands[0].share, 1e-3);  // none within 0.1
  EXPECT_DOUBLE_EQ(out.bands[1].share, 1.0);
  EXPECT_EQ(out.out_of_tolerance, 0u);
  // Inward, the points within 0.2 mm of an edge come nearer the other face.
  const InspectionReport in =
      InspectAtIdentity(OffsetSample(Block(), 50000, -0.2, 4), BlockModel());
  EXPECT_NEAR(in.deviation.mean, -0.2, 0.005);
  EXPECT_NEAR(in.deviation.p50, -0.2, 1e-4);
  EXPECT_GE(in.deviation.min, -0.2 - 1e-4);
  EXPECT_LT(in.deviation.max, 0.0);
}

TEST(InspectionTest, PercentilesInterpolateBetweenRanks) {
  // Offsets 0.005, 0.015, ..., 0.995 mm above the top face: percentile q is
  // 0.005 + q x 0.99, between the two nearest ranks.
  Points scan(3, 100);
  for (int i = 0; i < 100; ++i) scan.col(i) << -40 + 0.7f * i, 0, 20.005f + 0.01f * i;
  const InspectionReport r = InspectAtIdentity(scan, BlockModel());
  EXPECT_NEAR(r.deviation.min, 0.005, 1e-5);
  EXPECT_NEAR(r.deviation.max, 0.995, 1e-5);
  EXPECT_NEAR(r.deviation.mean, 0.5, 1e-5);
  EXPECT_NEAR(r.deviation.p50, 0.5, 1e-5);
  EXPECT_NEAR(r.deviation.p90, 0.896, 1e-5);
  EXPECT_NEAR(r.deviation.p95, 0.9455, 1e-5);
  EXPECT_NEAR(r.deviation.p99, 0.9851, 1e-5);
  EXPECT_NEAR(r.deviation.std, std::sqrt((100.0 * 100 - 1) / 12) * 0.01, 1e-5);
  EXPECT_EQ(r.bands[0].points, 10u);   // 0.005 ... 0.095
  EXPECT_EQ(r.out_of_tolerance, 70u);  // 0.305 ... 0.995
}

TEST(InspectionTest, AScanInMetresAgainstAMillimetreModelReportsMetres) {
  const Points millimetres = OffsetSample(Block(), 50000, 0.2, 5);
  const Points metres = millimetres / 1000.0f;
  const InspectionReport r = InspectAtIdentity(metres, BlockModel(), {}, 1000.0, 0.0005);
  EXPECT_NEAR(r.deviation.mean, 0.0002, 1e-7);
  EXPECT_NEAR(r.deviation.max, 0.0002, 1e-7);
  ASSERT_EQ(r.bands.size(), 3u);
  EXPECT_NEAR(r.bands[0].limit, 0.0001, 1e-12);
  EXPECT_NEAR(r.bands[1].limit, 0.0003, 1e-12);
  EXPECT_NEAR(r.bands[2].limit, 0.001, 1e-12);
  EXPECT_NEAR(r.tolerance, 0.0003, 1e-12);
  EXPECT_NEAR(r.max_deviation, 0.003, 1e-12);
  EXPECT_GT(r.coverage_radius, 0.0005);
  EXPECT_LT(r.coverage_radius, 0.0015);
  EXPECT_GT(r.coverage, 0.95);
  EXPECT_EQ(r.out_of_tolerance, 0u);
}

TEST(InspectionTest, DefaultBandsAreMillimetresInEveryCadUnit) {
  for (LengthUnit unit :
       {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre, LengthUnit::kInch}) {
    // The block read as if in `unit`, the scan in a unit 2x the CAD's.
    const auto cad = ModelOf(Block(), unit);
    const double s = 2.0;
    const Points scan = OffsetSample(Block(), 100, 0.0, 6) / static_cast<float>(s);
    const InspectionReport r = InspectAtIdentity(scan, *cad, {}, s, 0.0);
    const double millimetre = UnitScale(LengthUnit::kMillimetre, unit) / s;
    ASSERT_EQ(r.bands.size(), 3u);
    EXPECT_NEAR(r.bands[0].limit, 0.1 * millimetre, 1e-12 * millimetre) << ToString(unit);
    EXPECT_NEAR(r.bands[2].limit, 1.0 * millimetre, 1e-12 * millimetre) << ToString(unit);
    EXPECT_NEAR(r.tolerance, 0.3 * millimetre, 1e-12 * millimetre) << ToString(unit);
  }
}

TEST(InspectionTest, TheRegistrationsTransformBringsTheScanOntoTheModel) {
  const Points cad_frame = OffsetSample(Block(), 20000, 0.2, 7);
  Eigen::Matrix4d cad_to_scan = Eigen::Matrix4d::Identity();
  cad_to_scan.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  cad_to_scan.topRightCorner<3, 1>() << 120, -40, 900;
  const Points scan = ((cad_to_scan.topLeftCorner<3, 3>() * cad_frame.cast<double>()).colwise() +
                       cad_to_scan.topRightCorner<3, 1>())
                          .cast<float>();
  const Eigen::Matrix4d transform = cad_to_scan.inverse();
  const InspectionInput input{.scan = scan, .transform = transform, .registration_tolerance = 0.5};
  const InspectionReport r = Inspect(input, BlockModel(), {});
  EXPECT_EQ(r.inspected, 20000u);
  EXPECT_NEAR(r.deviation.mean, 0.2, 1e-3);
  EXPECT_NEAR(r.deviation.min, 0.2, 1e-3);
  EXPECT_NEAR(r.deviation.max, 0.2, 1e-3);
}

TEST(InspectionTest, PointsBeyondTheGateAreUnrelatedAndLeftOutOfTheStatistics) {
  // The part on a fixture plate 20 mm below it: its points are not the part's.
  const Eigen::Index part = 20000;
  Points scan(3, part + 500);
  scan.leftCols(part) = OffsetSample(Block(), part, 0.2, 8);
  Rng rng(9);
  for (Eigen::Index i = part; i < scan.cols(); ++i)
    scan.col(i) << rng.Uniform(-80, 80), rng.Uniform(-60, 60), -40;
  const InspectionReport r = InspectAtIdentity(scan, BlockModel());
  EXPECT_EQ(r.inspected, static_cast<uint64_t>(part));
  EXPECT_EQ(r.unrelated, 500u);
  EXPECT_NEAR(r.deviation.mean, 0.2, 1e-4);
  EXPECT_NEAR(r.deviation.max, 0.2, 1e-4);
  EXPECT_EQ(r.out_of_tolerance, 0u);
  // A gate wide enough takes them in.
  InspectionSettings wide;
  wide.max_deviation = 100.0;
  const InspectionReport w = InspectAtIdentity(scan, BlockModel(), wide);
  EXPECT_EQ(w.inspected, static_cast<uint64_t>(part + 500));
  EXPECT_EQ(w.unrelated, 0u);
  EXPECT_EQ(w.out_of_tolerance, 500u);
  EXPECT_NEAR(w.deviation.max, 40.0, 25.0);
  // The default gate follows a registration tolerance wider than 3 x 1 mm.
  EXPECT_DOUBLE_EQ(InspectAtIdentity(scan, BlockModel(), {}, 1.0, 25.0).max_deviation, 25.0);
}

TEST(InspectionTest, PerPointDeviationsKeepTheScansOrderWithNaNForNonFinitePoints) {
  Points scan = OffsetSample(Block(), 1000, 0.0, 10);
  scan.col(0).setConstant(std::numeric_limits<float>::quiet_NaN());
  scan(1, 17) = std::numeric_limits<float>::infinity();
  scan.col(999) << 0, 0, 80;  // 60 mm above the top: unrelated, but its deviation is kept
  InspectionSettings settings;
  settings.per_point = true;
  const InspectionReport r = InspectAtIdentity(scan, BlockModel(), settings);
  ASSERT_EQ(r.deviations.size(), 1000u);
  EXPECT_TRUE(std::isnan(r.deviations[0]));
  EXPECT_TRUE(std::isnan(r.deviations[17]));
  EXPECT_NEAR(r.deviations[999], 60.0, 1e-4);
  EXPECT_EQ(r.inspected, 997u);
  EXPECT_EQ(r.unrelated, 1u);
  for (Eigen::Index i = 1; i < 999; ++i) {
    if (i == 17) continue;
    EXPECT_EQ(r.deviations[static_cast<size_t>(i)],
              BlockModel().surface->Closest(scan.col(i)).distance)
        << i;
  }
}

TEST(InspectionTest, NothingToInspectGivesZerosNotNaN) {
  Points far = Points::Constant(3, 50, 500.0f);
  far.col(3).setConstant(std::nanf(""));
  const InspectionReport r = InspectAtIdentity(far, BlockModel());
  EXPECT_EQ(r.inspected, 0u);
  EXPECT_EQ(r.unrelated, 49u);
  EXPECT_EQ(r.coverage, 0.0);
  for (double v : {r.deviation.mean, r.deviation.std, r.deviation.min, r.deviation.max,
                   r.deviation.p50, r.deviation.p90, r.deviation.p95, r.deviation.p99})
    EXPECT_EQ(v, 0.0);
  for (const BandShare& band : r.bands) EXPECT_EQ(band.share, 0.0);
  EXPECT_FALSE(std::isnan(r.coverage_radius));
  const InspectionReport empty = InspectAtIdentity(Points(3, 0), BlockModel());
  EXPECT_EQ(empty.inspected, 0u);
  EXPECT_EQ(empty.deviation.mean, 0.0);
}

TEST(InspectionTest, ACloudModelGivesUnsignedDistances) {
  auto cad = std::make_shared<CadModel>();
  cad->surface = std::make_shared<const SurfaceDistance>(OffsetSample(Block(), 200000, 0.0, 11));
  cad->evaluation_points = OffsetSample(Block(), 20000, 0.0, 12);
  const InspectionReport r = InspectAtIdentity(OffsetSample(Block(), 20000, -0.2, 13), *cad);
  EXPECT_EQ(r.reference, SurfaceKind::kPoints);
  EXPECT_GE(r.deviation.min, 0.0);
  EXPECT_NEAR(r.deviation.p50, 0.2, 0.1);
}

TEST(InspectionTest, TheLibraryBuildsTheSurfaceOfMeshesAndClouds) {
  CadLibrarySettings settings;
  settings.network_points = 64;
  settings.fine_points = 512;
  settings.evaluation_points = 1024;
  settings.evaluation_spacing = 0.02;
  const auto mesh_model = CadLibrary::BuildModel("block", Block(), nullptr, settings);
  ASSERT_NE(mesh_model->surface, nullptr);
  EXPECT_EQ(mesh_model->surface->kind(), SurfaceKind::kMesh);
  EXPECT_NEAR(mesh_model->surface->area(), 24800, 1e-6);
  EXPECT_NEAR(mesh_model->surface->Closest({0, 0, 25}).distance, 5, 1e-5);
  PointCloud cloud;
  cloud.points = OffsetSample(Block(), 3000, 0.0, 14);
  const auto cloud_model = CadLibrary::BuildModel("block-cloud", cloud, 0, nullptr, settings);
  ASSERT_NE(cloud_model->surface, nullptr);
  EXPECT_EQ(cloud_model->surface->kind(), SurfaceKind::kPoints);
  EXPECT_EQ(cloud_model->surface->points().cols(), 3000);
}

TEST(InspectionTest, AModelWithoutASurfaceCannotBeInspected) {
  CadModel cad;
  cad.id = "bare";
  try {
    InspectAtIdentity(OffsetSample(Block(), 100, 0.0, 15), cad);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFailedPrecondition);
    EXPECT_THAT(e.what(), HasSubstr("'bare'"));
  }
}

std::string ValidationMessage(const InspectionSettings& settings) {
  try {
    ValidateInspectionSettings(settings);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    return e.what();
  }
  return "valid";
}

TEST(InspectionTest, ValidationNamesTheBadSetting) {
  const auto bands = [](std::vector<double> b) {
    InspectionSettings s;
    s.bands = std::move(b);
    return ValidationMessage(s);
  };
  EXPECT_EQ(bands({}), "valid");
  EXPECT_EQ(bands({0.05, 0.2, 0.5, 2.0}), "valid");
  EXPECT_THAT(bands({0.1, 0.1}), HasSubstr("bands[1] (0.1) must be larger than bands[0] (0.1)"));
  EXPECT_THAT(bands({0.1, 0.3, 0.2}), HasSubstr("bands[2] (0.2) must be larger than bands[1]"));
  EXPECT_THAT(bands({0.1, std::nan("")}), HasSubstr("bands[1] must be a positive finite"));
  EXPECT_THAT(bands({-0.1, 0.3}), HasSubstr("bands[0] must be a positive finite"));
  EXPECT_THAT(bands({0.0}), HasSubstr("bands[0]"));
  EXPECT_THAT(bands({0.1, INFINITY}), HasSubstr("bands[1]"));
  InspectionSettings s;
  s.tolerance = 0.0;
  EXPECT_THAT(ValidationMessage(s), HasSubstr("tolerance must be a positive finite"));
  s.tolerance = std::nan("");
  EXPECT_THAT(ValidationMessage(s), HasSubstr("tolerance"));
  s.tolerance = 0.3;
  s.max_deviation = -1.0;
  EXPECT_THAT(ValidationMessage(s), HasSubstr("max_deviation must be a positive finite"));
  s.max_deviation = INFINITY;
  EXPECT_THAT(ValidationMessage(s), HasSubstr("max_deviation"));
  // Inspect checks them too.
  InspectionSettings bad;
  bad.bands = {0.3, 0.1};
  EXPECT_THROW(InspectAtIdentity(OffsetSample(Block(), 100, 0.0, 16), BlockModel(), bad), Error);
}

TEST(InspectionTest, TheColourMapDivergesFromWhite) {
  const auto same = [](Rgb c, uint8_t r, uint8_t g, uint8_t b) {
    return c.r == r && c.g == g && c.b == b;
  };
  EXPECT_TRUE(same(DeviationColour(0.0, 0.3), 255, 255, 255));
  EXPECT_TRUE(same(DeviationColour(0.3, 0.3), 255, 0, 0));
  EXPECT_TRUE(same(DeviationColour(-0.3, 0.3), 0, 0, 255));
  EXPECT_TRUE(same(DeviationColour(9.0, 0.3), 255, 0, 0));
  EXPECT_TRUE(same(DeviationColour(-9.0, 0.3), 0, 0, 255));
  EXPECT_TRUE(same(DeviationColour(0.15, 0.3), 255, 128, 128));
  EXPECT_TRUE(same(DeviationColour(-0.15, 0.3), 128, 128, 255));
  EXPECT_TRUE(same(DeviationColour(std::nan(""), 0.3), 128, 128, 128));
  EXPECT_THROW(DeviationColour(0.1, 0.0), Error);
  EXPECT_THROW(DeviationColour(0.1, std::nan("")), Error);
}

// The acceptance: a block with its top face pushed out by 0.5 mm,
// scanned densely with 0.02 mm noise, inspected against the nominal block.
TEST(InspectionTest, AShiftedFaceStandsOutOfTolerance) {
  TriangleMesh defect = Block();
  for (Eigen::Index v = 0; v < defect.vertices.cols(); ++v)
    if (defect.vertices(2, v) == 20.0f) defect.vertices(2, v) = 20.5f;
  const PointCloud sample = SampleSurfaceUniform(defect, 150000, 17);
  Rng rng(18);
  Points scan = sample.points;
  for (Eigen::Index i = 0; i < scan.cols(); ++i)
    for (int k = 0; k < 3; ++k) scan(k, i) += static_cast<float>(rng.Normal(0.0, 0.02));
  InspectionSettings settings;
  settings.per_point = true;
  const InspectionReport r = InspectAtIdentity(scan, BlockModel(), settings, 1.0, 1.23);
  ASSERT_EQ(r.deviations.size(), static_cast<size_t>(scan.cols()));
  uint64_t top = 0, top_out = 0, other = 0, other_out = 0;
  for (Eigen::Index i = 0; i < scan.cols(); ++i) {
    const bool on_top = sample.normals(2, i) > 0.5f && sample.points(2, i) > 20.25f;
    const bool out = std::abs(r.deviations[static_cast<size_t>(i)]) > 0.3f;
    (on_top ? top : other) += 1;
    (on_top ? top_out : other_out) += out;
  }
  ASSERT_GT(top, 30000u);  // 6000 of 25000 mm²
  EXPECT_GE(top_out, top * 95 / 100);
  EXPECT_LE(other_out, other / 100);
  EXPECT_EQ(r.out_of_tolerance, top_out + other_out);
  EXPECT_EQ(r.inspected, static_cast<uint64_t>(scan.cols()));
}

}  // namespace
}  // namespace r3pm
