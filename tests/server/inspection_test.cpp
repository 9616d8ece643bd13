// Register with options.inspection through the shared in-process server: the
// aligned sample scan is measured against the CAD mesh (bands, tolerance,
// statistics, coverage, per-point deviations in the order sent); bad inspection
// options are INVALID_ARGUMENT naming the field; the Python client reads it all.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "client/scan_upload.h"
#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

grpc::Status Register(const v1::ScanHeader& header, const Points& points,
                      v1::RegistrationResult* result) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  return client::RegisterScan(*stub, context, header, points, result, 1000);
}

Eigen::Matrix4d ToMatrix(const v1::Transform& t) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = t.matrix(4 * r + c);
  return m;
}

std::vector<float> Deviations(const v1::Inspection& inspection) {
  std::vector<float> out(inspection.deviations_f32().size() / sizeof(float));
  std::memcpy(out.data(), inspection.deviations_f32().data(), out.size() * sizeof(float));
  return out;
}

// What holds of every inspection, whatever its settings.
void ExpectConsistent(const v1::RegistrationResult& result) {
  ASSERT_TRUE(result.has_inspection());
  const v1::Inspection& i = result.inspection();
  EXPECT_EQ(i.reference(), v1::INSPECTION_REFERENCE_MESH);
  EXPECT_EQ(i.inspected_points() + i.unrelated_points(),
            result.points_received() - result.non_finite_dropped());
  EXPECT_GT(i.inspected_points(), result.points_received() / 2) << "the scan is aligned";
  double previous_limit = 0, previous_share = 0;
  for (const v1::ToleranceBand& band : i.bands()) {
    EXPECT_GT(band.limit(), previous_limit);
    EXPECT_GE(band.share(), previous_share) << "band " << band.limit();
    EXPECT_LE(band.points(), i.inspected_points());
    EXPECT_NEAR(band.share(),
                static_cast<double>(band.points()) / static_cast<double>(i.inspected_points()),
                1e-12);
    previous_limit = band.limit();
    previous_share = band.share();
  }
  EXPECT_LE(i.out_of_tolerance_points(), i.inspected_points());
  // Order statistics of the inspected points, all within max_deviation.
  const double eps = 1e-9;
  EXPECT_LE(-i.max_deviation() - eps, i.deviation_min());
  EXPECT_LE(i.deviation_min(), i.deviation_p50());
  EXPECT_LE(i.deviation_p50(), i.deviation_p90());
  EXPECT_LE(i.deviation_p90(), i.deviation_p95());
  EXPECT_LE(i.deviation_p95(), i.deviation_p99());
  EXPECT_LE(i.deviation_p99(), i.deviation_max());
  EXPECT_LE(i.deviation_max(), i.max_deviation() + eps);
  EXPECT_GE(i.deviation_mean(), i.deviation_min());
  EXPECT_LE(i.deviation_mean(), i.deviation_max());
  EXPECT_GE(i.deviation_std(), 0);
  EXPECT_GT(i.coverage(), 0);
  EXPECT_LE(i.coverage(), 1);
  // The registration's tolerance plus the scan's spacing.
  EXPECT_GT(i.coverage_radius(), result.tolerance());
  EXPECT_GT(result.stage_times().inspect_ms(), 0);
  EXPECT_GE(result.stage_times().pipeline_ms(), result.stage_times().inspect_ms());
}

TEST(Inspection, DefaultsOnTheSampleScanAndThePoseFittedToTheSurface) {
  v1::ScanHeader header = Header(World().cad_id, "inspect-1", 5);
  header.mutable_options()->mutable_inspection();  // present, every field the default
  v1::RegistrationResult inspected;
  const grpc::Status status = Register(header, World().scan.points, &inspected);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ExpectConsistent(inspected);
  const v1::Inspection& i = inspected.inspection();
  // Defaults: bands 0.1, 0.3, 1.0 mm, tolerance 0.3 mm (the CAD's unit here),
  // max_deviation max(3 x the largest band, the registration's tolerance).
  ASSERT_EQ(i.bands_size(), 3);
  EXPECT_NEAR(i.bands(0).limit(), 0.1, 1e-12);
  EXPECT_NEAR(i.bands(1).limit(), 0.3, 1e-12);
  EXPECT_NEAR(i.bands(2).limit(), 1.0, 1e-12);
  EXPECT_LT(i.bands(0).share(), i.bands(2).share());
  EXPECT_NEAR(i.tolerance(), 0.3, 1e-12);
  EXPECT_NEAR(i.max_deviation(), std::max(3.0, inspected.tolerance()), 1e-9);
  // The tolerance is the middle band: what is not within it is out of tolerance.
  EXPECT_EQ(i.out_of_tolerance_points(), i.inspected_points() - i.bands(1).points());
  EXPECT_TRUE(i.deviations_f32().empty()) << "not asked for";

  // The inspection fits the registration's pose to the CAD surface first: it
  // lands nearer the true pose and fits no worse; the same as the offline
  // Registrar's with the inspection on.
  v1::RegistrationResult plain;
  ASSERT_TRUE(Register(Header(World().cad_id, "inspect-0", 5), World().scan.points, &plain).ok());
  EXPECT_FALSE(plain.has_inspection());
  EXPECT_EQ(plain.stage_times().inspect_ms(), 0);
  // RMS displacement of the scan's points from where the true pose puts them.
  const Points& points = World().scan.points;
  const Points at_truth =
      (World().scan_pose.topLeftCorner<3, 3>().transpose().cast<float>() *
       (points.colwise() - World().scan_pose.topRightCorner<3, 1>().cast<float>()));
  const auto error = [&](const v1::Transform& t) {
    const Eigen::Matrix4d m = ToMatrix(t);
    const Points moved = (m.topLeftCorner<3, 3>().cast<float>() * points).colwise() +
                         m.topRightCorner<3, 1>().cast<float>();
    return std::sqrt((moved - at_truth).colwise().squaredNorm().mean());
  };
  EXPECT_LT(error(inspected.transform()), 0.02);  // mm: the sample's noise is 0.08
  EXPECT_LE(error(inspected.transform()), error(plain.transform()) + 1e-3);
  EXPECT_GE(inspected.fitness(), plain.fitness() - 1e-12);
  EXPECT_TRUE(
      ToMatrix(inspected.transform())
          .isApprox(OfflineResult(World().scan, World().cad_id, 5, InspectionSettings{}).transform,
                    1e-9));
}

TEST(Inspection, ReturnDeviationsGivesOnePerPointInTheOrderSent) {
  PointCloud scan = World().scan;
  std::vector<Eigen::Index> non_finite;
  for (Eigen::Index i = 3; i < scan.size(); i += 157) {
    scan.points(i % 3, i) = std::numeric_limits<float>::quiet_NaN();
    non_finite.push_back(i);
  }
  v1::ScanHeader header = Header(World().cad_id, "inspect-deviations", 5);
  v1::InspectionOptions* options = header.mutable_options()->mutable_inspection();
  for (const double band : {0.05, 0.5, 2.0}) options->add_bands(band);
  options->set_tolerance(0.5);
  options->set_max_deviation(5.0);
  options->set_return_deviations(true);
  v1::RegistrationResult result;
  const grpc::Status status = Register(header, scan.points, &result);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(result.non_finite_dropped(), non_finite.size());
  ExpectConsistent(result);
  const v1::Inspection& i = result.inspection();
  ASSERT_EQ(i.bands_size(), 3);
  EXPECT_NEAR(i.bands(0).limit(), 0.05, 1e-12);
  EXPECT_NEAR(i.bands(2).limit(), 2.0, 1e-12);
  EXPECT_NEAR(i.tolerance(), 0.5, 1e-12);
  EXPECT_NEAR(i.max_deviation(), 5.0, 1e-12);

  ASSERT_EQ(i.deviations_f32().size(), 4 * result.points_received());
  const std::vector<float> deviations = Deviations(i);
  // NaN exactly where the points were not finite.
  std::vector<Eigen::Index> nan_at;
  for (size_t k = 0; k < deviations.size(); ++k)
    if (std::isnan(deviations[k])) nan_at.push_back(static_cast<Eigen::Index>(k));
  EXPECT_EQ(nan_at, non_finite);
  // The figures are those of the values returned (float32 on the wire: margins).
  const double n = static_cast<double>(i.inspected_points());
  uint64_t within_max = 0, out_of_tolerance = 0;
  std::vector<uint64_t> in_band(3, 0);
  double sum = 0;
  for (const float d : deviations) {
    if (!std::isfinite(d) || std::abs(d) > i.max_deviation()) continue;
    ++within_max;
    sum += d;
    out_of_tolerance += std::abs(d) > i.tolerance();
    for (int b = 0; b < 3; ++b) in_band[b] += std::abs(d) <= i.bands(b).limit();
  }
  EXPECT_NEAR(static_cast<double>(within_max), n, 1 + 1e-3 * n);
  EXPECT_NEAR(static_cast<double>(out_of_tolerance),
              static_cast<double>(i.out_of_tolerance_points()), 1 + 1e-3 * n);
  for (int b = 0; b < 3; ++b)
    EXPECT_NEAR(static_cast<double>(in_band[b]), static_cast<double>(i.bands(b).points()),
                1 + 1e-3 * n)
        << "band " << b;
  EXPECT_NEAR(sum / static_cast<double>(within_max), i.deviation_mean(), 1e-4);
}

TEST(Inspection, DefaultBandsAreInTheScanUnit) {
  PointCloud scan_cm = World().scan;
  scan_cm.points /= 10.0f;
  v1::ScanHeader header = Header(World().cad_id, "inspect-cm", 5);
  header.set_unit(v1::LENGTH_UNIT_CENTIMETRE);
  header.mutable_options()->mutable_inspection();
  v1::RegistrationResult result;
  const grpc::Status status = Register(header, scan_cm.points, &result);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ExpectConsistent(result);
  const v1::Inspection& i = result.inspection();
  ASSERT_EQ(i.bands_size(), 3);
  EXPECT_NEAR(i.bands(0).limit(), 0.01, 1e-12);
  EXPECT_NEAR(i.bands(1).limit(), 0.03, 1e-12);
  EXPECT_NEAR(i.bands(2).limit(), 0.1, 1e-12);
  EXPECT_NEAR(i.tolerance(), 0.03, 1e-12);
}

TEST(Inspection, SixteenBandsAreTheMost) {
  v1::ScanHeader header = Header(World().cad_id, "inspect-16");
  for (int b = 1; b <= 16; ++b) header.mutable_options()->mutable_inspection()->add_bands(0.1 * b);
  v1::RegistrationResult result;
  const grpc::Status status = Register(header, World().scan.points, &result);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ExpectConsistent(result);
  EXPECT_EQ(result.inspection().bands_size(), 16);
}

class InspectionErrors : public ::testing::Test {
 protected:
  // After every bad request a good one, inspected, still succeeds.
  void TearDown() override {
    QuickRequest good = AfterErrorRequest();
    good.header.mutable_options()->mutable_inspection();
    v1::RegistrationResult result;
    const grpc::Status status = Register(good.header, good.scan.points, &result);
    EXPECT_TRUE(status.ok()) << "server stopped serving: " << status.error_message();
    EXPECT_TRUE(result.has_inspection());
  }
  static void Expect(const std::function<void(v1::InspectionOptions&)>& set,
                     const std::string& mentions) {
    v1::ScanHeader header = Header(World().cad_id);
    set(*header.mutable_options()->mutable_inspection());
    v1::RegistrationResult result;
    const grpc::Status status = Register(header, World().scan.points, &result);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(mentions));
  }
};

TEST_F(InspectionErrors, BandsThatAreNotIncreasingPositiveAndFiniteNameTheBand) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto bands = [](std::vector<double> values) {
    return [values](v1::InspectionOptions& o) {
      for (const double v : values) o.add_bands(v);
    };
  };
  Expect(bands({0.3, 0.1}), "bands[1]");
  Expect(bands({0.1, 0.1}), "bands[1]");
  Expect(bands({0.1, 0.2, nan}), "bands[2]");
  Expect(bands({-0.1, 0.2}), "bands[0]");
  Expect(bands({0.0}), "bands[0]");
  Expect(bands({std::numeric_limits<double>::infinity()}), "bands[0]");
}

TEST_F(InspectionErrors, MoreThanSixteenBandsNameTheLimit) {
  Expect(
      [](v1::InspectionOptions& o) {
        for (int b = 1; b <= 17; ++b) o.add_bands(0.1 * b);
      },
      "options.inspection.bands has 17 entries; at most 16");
}

TEST_F(InspectionErrors, BadToleranceOrMaxDeviationNameTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Expect([](v1::InspectionOptions& o) { o.set_tolerance(-1); }, "options.inspection.tolerance");
  Expect([&](v1::InspectionOptions& o) { o.set_tolerance(nan); }, "options.inspection.tolerance");
  Expect([](v1::InspectionOptions& o) { o.set_max_deviation(-2); },
         "options.inspection.max_deviation");
  Expect([](v1::InspectionOptions& o) { o.set_max_deviation(INFINITY); },
         "options.inspection.max_deviation");
}

// The Python client through the real server: `register --inspect --json` prints
// the inspection as the CLI's JSON does, and `deviations` reads the per-point values.
TEST(Inspection, PythonClientReadsTheInspection) {
  if (std::string(R3PM_PYTHON).empty()) GTEST_SKIP() << "no /usr/bin/python3 with grpc_tools";
  v1::ScanHeader header = Header(World().cad_id, "inspect-cpp", 9);
  header.mutable_options()->mutable_inspection();
  v1::RegistrationResult served;
  ASSERT_TRUE(Register(header, World().scan.points, &served).ok());
  const v1::Inspection& i = served.inspection();

  const ProcessResult run =
      RunProcess({R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server",
                  SharedAddress(), "--json", "register", "--cad", World().cad_id, "--seed", "9",
                  "--inspect", World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto json = nlohmann::json::parse(run.out);
  const auto& got = json.at("inspection");
  EXPECT_EQ(got.at("reference"), "mesh");
  EXPECT_EQ(got.at("inspected_points").get<uint64_t>() + got.at("unrelated_points").get<uint64_t>(),
            std::stoull(json.at("points_received").get<std::string>()));
  EXPECT_NEAR(got.at("inspected_points").get<double>(), static_cast<double>(i.inspected_points()),
              1 + 1e-3 * static_cast<double>(i.inspected_points()));
  ASSERT_EQ(got.at("bands").size(), 3u);
  for (int b = 0; b < 3; ++b) {
    EXPECT_NEAR(got.at("bands").at(b).at("limit").get<double>(), i.bands(b).limit(), 1e-12);
    EXPECT_NEAR(got.at("bands").at(b).at("share").get<double>(), i.bands(b).share(), 1e-3);
  }
  for (const char* key : {"mean", "std", "min", "max", "p50", "p90", "p95", "p99"})
    EXPECT_TRUE(got.at("deviation").at(key).is_number()) << key;
  EXPECT_NEAR(got.at("deviation").at("mean").get<double>(), i.deviation_mean(), 1e-4);
  EXPECT_NEAR(got.at("coverage").get<double>(), i.coverage(), 1e-3);
  EXPECT_NEAR(got.at("tolerance").get<double>(), 0.3, 1e-12);
  for (const char* key : {"max_deviation", "out_of_tolerance_points", "coverage_radius"})
    EXPECT_TRUE(got.contains(key)) << key;

  // The library call: inspection=pb.InspectionOptions(return_deviations=True).
  const char* script = R"(
import json, sys
import numpy as np, r3pm_client
pb = r3pm_client.pb
points = np.asarray(r3pm_client.read_points(sys.argv[2]))
with r3pm_client.Client(sys.argv[1]) as client:
    result = client.register("angle_bracket", points, seed=9,
                             inspection=pb.InspectionOptions(return_deviations=True))
d = r3pm_client.deviations(result)
i = r3pm_client.inspection(result)
print(json.dumps({"n": len(d), "dtype": str(d.dtype), "inspected": i["inspected_points"],
                  "within": int((np.abs(d) <= i["max_deviation"]).sum()),
                  "mean": float(d[np.abs(d) <= i["max_deviation"]].mean())}))
)";
  const ProcessResult api =
      RunProcess({R3PM_PYTHON, "-c", script, SharedAddress(), World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  ASSERT_EQ(api.exit_code, 0) << api.err;
  const auto values = nlohmann::json::parse(api.out);
  EXPECT_EQ(values.at("n").get<int64_t>(), World().scan.size());
  EXPECT_EQ(values.at("dtype"), "float32");
  const double n = values.at("inspected").get<double>();
  EXPECT_NEAR(values.at("within").get<double>(), n, 1 + 1e-3 * n);
  EXPECT_NEAR(values.at("mean").get<double>(), i.deviation_mean(), 1e-4);
}

}  // namespace
}  // namespace r3pm::testing
