// Registering through the service gives what the offline Registrar gives, through
// every client; streams answer in order; List and Info describe what was loaded.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "client/scan_upload.h"
#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

Eigen::Matrix4d ToMatrix(const v1::Transform& t) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = t.matrix(4 * r + c);
  return m;
}

// The service must add nothing and lose nothing: same input, seed and options as
// the offline Registrar give the same numbers (both run single-threaded).
void ExpectSameAsOffline(const v1::RegistrationResult& served, const RegistrationResult& offline) {
  ASSERT_EQ(served.transform().matrix_size(), 16);
  EXPECT_TRUE(ToMatrix(served.transform()).isApprox(offline.transform, 1e-12))
      << "served\n"
      << ToMatrix(served.transform()) << "\noffline\n"
      << offline.transform;
  EXPECT_DOUBLE_EQ(served.fitness(), offline.quality.fitness);
  EXPECT_DOUBLE_EQ(served.chamfer_distance(), offline.quality.chamfer);
  EXPECT_DOUBLE_EQ(served.tolerance(), offline.quality.tau);
  EXPECT_EQ(served.inlier_count(), static_cast<uint64_t>(offline.quality.inliers));
  EXPECT_EQ(served.inlier_rmse_defined(), offline.quality.inlier_rmse.has_value());
  if (offline.quality.inlier_rmse) {
    EXPECT_DOUBLE_EQ(served.inlier_rmse(), *offline.quality.inlier_rmse);
  }
  EXPECT_EQ(served.points_received(), static_cast<uint64_t>(offline.points_received));
  EXPECT_EQ(served.points_used(), static_cast<uint64_t>(offline.points_used));
  EXPECT_EQ(served.non_finite_dropped(), static_cast<uint64_t>(offline.non_finite_dropped));
  EXPECT_EQ(served.cad_id(), offline.cad_id);
  // The verdict and the record of the search travel too.
  EXPECT_EQ(served.verdict().status(), static_cast<int>(offline.verdict.status) + 1);
  EXPECT_DOUBLE_EQ(served.verdict().score(), offline.verdict.score);
  EXPECT_DOUBLE_EQ(served.verdict().margin(), offline.verdict.margin);
  EXPECT_EQ(served.hypotheses().tried(), static_cast<uint32_t>(offline.record.hypotheses));
  EXPECT_EQ(served.hypotheses().winner(), static_cast<int>(offline.record.winner) + 1);
}

// A result printed as proto3 JSON by a client, back into the message.
v1::RegistrationResult FromClientJson(const std::string& text) {
  const auto json = nlohmann::json::parse(text);
  v1::RegistrationResult result;
  for (const auto& v : json.at("transform").at("matrix")) result.mutable_transform()->add_matrix(v);
  result.set_fitness(json.at("fitness").get<double>());
  result.set_chamfer_distance(json.at("chamfer_distance").get<double>());
  result.set_tolerance(json.at("tolerance").get<double>());
  result.set_inlier_rmse(json.at("inlier_rmse").get<double>());
  result.set_inlier_rmse_defined(json.at("inlier_rmse_defined").get<bool>());
  // proto3 JSON writes 64-bit integers as strings.
  auto u64 = [&](const char* key) { return std::stoull(json.at(key).get<std::string>()); };
  result.set_inlier_count(u64("inlier_count"));
  result.set_points_received(u64("points_received"));
  result.set_points_used(u64("points_used"));
  result.set_non_finite_dropped(u64("non_finite_dropped"));
  result.set_cad_id(json.at("cad_id").get<std::string>());
  result.set_request_id(json.at("request_id").get<std::string>());
  result.set_model_version(json.at("model_version").get<std::string>());
  const auto& verdict = json.at("verdict");
  v1::VerdictStatus status;
  if (!v1::VerdictStatus_Parse(verdict.at("status").get<std::string>(), &status))
    status = v1::VERDICT_STATUS_UNSPECIFIED;
  result.mutable_verdict()->set_status(status);
  result.mutable_verdict()->set_score(verdict.at("score").get<double>());
  result.mutable_verdict()->set_margin(verdict.at("margin").get<double>());
  const auto& record = json.at("hypotheses");
  v1::HypothesisSource winner;
  if (!v1::HypothesisSource_Parse(record.at("winner").get<std::string>(), &winner))
    winner = v1::HYPOTHESIS_SOURCE_UNSPECIFIED;
  result.mutable_hypotheses()->set_winner(winner);
  result.mutable_hypotheses()->set_tried(record.at("tried").get<uint32_t>());
  return result;
}

TEST(Registration, RegisterEqualsOfflineRegistrar) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::RegistrationResult result;
  const auto header = Header(World().cad_id, "stub-1", 5);
  const grpc::Status status =
      client::RegisterScan(*stub, context, header, World().scan.points, &result, 1000);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ExpectSameAsOffline(result, OfflineResult(World().scan, World().cad_id, 5));
  EXPECT_EQ(result.request_id(), "stub-1");
  EXPECT_EQ(result.model_version(), "test-seed-3");
  EXPECT_EQ(result.unit(), v1::LENGTH_UNIT_MILLIMETRE);
  EXPECT_GT(result.stage_times().total_ms(), 0);
  EXPECT_GE(result.stage_times().total_ms(), result.stage_times().pipeline_ms());
}

TEST(Registration, CppClientResultEqualsOfflineRegistrar) {
  const ProcessResult run = RunProcess({R3PM_CLIENT_BINARY, "--server", SharedAddress(), "--json",
                                        "register", "--cad", World().cad_id, "--seed", "7",
                                        "--request-id", "cpp-1", World().scan_path.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const v1::RegistrationResult result = FromClientJson(run.out);
  ExpectSameAsOffline(result, OfflineResult(World().scan, World().cad_id, 7));
  EXPECT_EQ(result.request_id(), "cpp-1");
}

TEST(Registration, PythonClientResultEqualsOfflineRegistrar) {
  if (std::string(R3PM_PYTHON).empty()) GTEST_SKIP() << "no /usr/bin/python3 with grpc_tools";
  const ProcessResult run =
      RunProcess({R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server",
                  SharedAddress(), "--json", "register", "--cad", World().cad_id, "--seed", "9",
                  "--request-id", "py-1", World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const v1::RegistrationResult result = FromClientJson(run.out);
  ExpectSameAsOffline(result, OfflineResult(World().scan, World().cad_id, 9));
  EXPECT_EQ(result.request_id(), "py-1");
}

TEST(Registration, ClientsReportErrorsWithStatusNameAndExitNonZero) {
  const ProcessResult cpp = RunProcess({R3PM_CLIENT_BINARY, "--server", SharedAddress(), "register",
                                        "--cad", "no_such_part", World().scan_path.string()});
  EXPECT_NE(cpp.exit_code, 0);
  EXPECT_THAT(cpp.err, ::testing::HasSubstr("NOT_FOUND"));
  EXPECT_THAT(cpp.err, ::testing::HasSubstr("no_such_part"));
  if (std::string(R3PM_PYTHON).empty()) return;
  const ProcessResult py =
      RunProcess({R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server",
                  SharedAddress(), "register", "--cad", "no_such_part", World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  EXPECT_NE(py.exit_code, 0);
  EXPECT_THAT(py.err, ::testing::HasSubstr("NOT_FOUND"));
}

TEST(Registration, StreamOfFiveScansAnswersFiveResultsInOrder) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  auto stream = stub->RegisterStream(&context);
  const std::vector<std::string> parts = {"angle_bracket", "flange", "square_peg", "flange",
                                          "angle_bracket"};
  std::vector<PointCloud> scans;
  for (size_t i = 0; i < parts.size(); ++i) {
    scans.push_back(MakeScan(parts[i], World().scan_pose, 1000 + 200 * static_cast<int>(i), i));
    const auto header = Header(parts[i], "line-" + std::to_string(i), 1);
    ASSERT_TRUE(client::ForEachScanChunk(header, scans.back().points, 500,
                                         [&](const v1::ScanChunk& c) { return stream->Write(c); }));
  }
  stream->WritesDone();
  std::vector<v1::RegistrationResult> results;
  v1::RegistrationResult result;
  while (stream->Read(&result)) results.push_back(result);
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(results.size(), parts.size());
  for (size_t i = 0; i < parts.size(); ++i) {
    EXPECT_FALSE(results[i].has_failure()) << results[i].failure().message();
    EXPECT_EQ(results[i].scan_index(), i);
    EXPECT_EQ(results[i].request_id(), "line-" + std::to_string(i));
    EXPECT_EQ(results[i].cad_id(), parts[i]);
    EXPECT_EQ(results[i].points_received(), static_cast<uint64_t>(scans[i].size()));
  }
  ExpectSameAsOffline(results[2], OfflineResult(scans[2], parts[2], 1));
}

TEST(Registration, StreamReportsAFailedScanInBandAndGoesOn) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  auto stream = stub->RegisterStream(&context);
  const PointCloud scan = MakeScan("flange", Eigen::Matrix4d::Identity(), 800, 3);
  for (const char* cad : {"flange", "no_such_part", "flange"}) {
    ASSERT_TRUE(client::ForEachScanChunk(Header(cad), scan.points, 300,
                                         [&](const auto& c) { return stream->Write(c); }));
  }
  // A header-only scan: empty.
  v1::ScanChunk empty;
  *empty.mutable_header() = Header("flange", "empty");
  empty.set_end_of_scan(true);
  ASSERT_TRUE(stream->Write(empty));
  stream->WritesDone();
  std::vector<v1::RegistrationResult> results;
  v1::RegistrationResult result;
  while (stream->Read(&result)) results.push_back(result);
  ASSERT_TRUE(stream->Finish().ok());
  ASSERT_EQ(results.size(), 4u);
  EXPECT_FALSE(results[0].has_failure());
  ASSERT_TRUE(results[1].has_failure());
  EXPECT_EQ(results[1].failure().code_name(), "NOT_FOUND");
  EXPECT_THAT(results[1].failure().message(), ::testing::HasSubstr("no_such_part"));
  EXPECT_FALSE(results[2].has_failure());
  ASSERT_TRUE(results[3].has_failure());
  EXPECT_EQ(results[3].failure().code_name(), "INVALID_ARGUMENT");
  EXPECT_THAT(results[3].failure().message(), ::testing::HasSubstr("no points"));
  EXPECT_EQ(results[3].request_id(), "empty");
}

TEST(Registration, StreamHalfClosedInsideAScanEndsWithInvalidArgument) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  auto stream = stub->RegisterStream(&context);
  v1::ScanChunk chunk;
  *chunk.mutable_header() = Header("flange");
  chunk.set_points_xyz(std::string(12 * 20, '\0'));
  ASSERT_TRUE(stream->Write(chunk));  // no end_of_scan
  stream->WritesDone();
  v1::RegistrationResult result;
  EXPECT_FALSE(stream->Read(&result));
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), ::testing::HasSubstr("end_of_scan"));
}

TEST(Registration, NonFinitePointsAreDroppedAndCounted) {
  PointCloud scan = World().scan;
  for (int i = 0; i < 25; ++i) scan.points(i % 3, 40 * i) = std::numeric_limits<float>::quiet_NaN();
  scan.points(0, 7) = std::numeric_limits<float>::infinity();
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::RegistrationResult result;
  ASSERT_TRUE(
      client::RegisterScan(*stub, context, Header(World().cad_id), scan.points, &result).ok());
  EXPECT_EQ(result.non_finite_dropped(), 26u);
  EXPECT_EQ(result.points_received(), static_cast<uint64_t>(scan.size()));
  ExpectSameAsOffline(result, OfflineResult(scan, World().cad_id, 0));
}

TEST(Registration, ScanUnitIsConvertedAndTheResultIsInTheScanUnit) {
  // The same scan in centimetres: the transform's translation is a tenth, the
  // rotation the same, distances a tenth.
  PointCloud scan_cm = World().scan;
  scan_cm.points /= 10.0f;
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::ScanHeader header = Header(World().cad_id);
  header.set_unit(v1::LENGTH_UNIT_CENTIMETRE);
  v1::RegistrationResult cm;
  ASSERT_TRUE(client::RegisterScan(*stub, context, header, scan_cm.points, &cm).ok());
  EXPECT_EQ(cm.unit(), v1::LENGTH_UNIT_CENTIMETRE);
  const RegistrationResult mm = OfflineResult(World().scan, World().cad_id, 0);
  const Eigen::Matrix4d t = ToMatrix(cm.transform());
  const Eigen::Matrix3d rotation = t.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation_mm = 10.0 * t.topRightCorner<3, 1>();
  EXPECT_TRUE(rotation.isApprox(mm.transform.topLeftCorner<3, 3>(), 1e-3)) << t << "\nvs mm\n"
                                                                           << mm.transform;
  EXPECT_TRUE(translation_mm.isApprox(mm.transform.topRightCorner<3, 1>(), 1e-3))
      << translation_mm.transpose() << " vs " << mm.transform.topRightCorner<3, 1>().transpose();
  EXPECT_NEAR(10.0 * cm.tolerance(), mm.quality.tau, 1e-3 * mm.quality.tau);
  EXPECT_NEAR(10.0 * cm.chamfer_distance(), mm.quality.chamfer, 1e-2 * mm.quality.chamfer);
}

TEST(Registration, ListCadModelsReturnsTheLoadedLibrary) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::ListCadModelsResponse response;
  ASSERT_TRUE(stub->ListCadModels(&context, {}, &response).ok());
  std::vector<std::string> ids;
  for (const auto& m : response.models()) {
    ids.push_back(m.cad_id());
    EXPECT_EQ(m.source_file(), m.cad_id() + ".ply");
    EXPECT_EQ(m.unit(), v1::LENGTH_UNIT_MILLIMETRE);
    EXPECT_NEAR(m.bounding_box_diagonal(), World().library.Get(m.cad_id()).bounding_box_diagonal,
                1e-4);
    EXPECT_GT(m.mesh_triangles(), 0u);
    const CadModel& cad = World().library.Get(m.cad_id());
    EXPECT_EQ(m.symmetry_rotations(), cad.symmetry.transforms.size());
    EXPECT_EQ(m.turned_axis_size(), cad.symmetry.revolution_axis ? 3 : 0) << m.cad_id();
  }
  EXPECT_EQ(ids, World().library.ids());
}

TEST(Registration, ServerInfoDescribesModelLibraryAndLimits) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::ServerInfo info;
  ASSERT_TRUE(stub->GetServerInfo(&context, {}, &info).ok());
  EXPECT_EQ(info.model_version(), "test-seed-3");
  EXPECT_EQ(info.weights_checksum(), World().net->weights().checksum);
  EXPECT_THAT(info.weights_checksum(), ::testing::StartsWith("sha256:"));
  EXPECT_THAT(info.architecture().feature_widths(),
              ::testing::ElementsAre(3, 64, 64, 64, 128, 1024));
  EXPECT_EQ(info.architecture().sinkhorn_iterations(), 5);
  EXPECT_FALSE(info.build().version().empty());
  EXPECT_FALSE(info.build().grpc_version().empty());
  EXPECT_EQ(info.cad_library().model_count(), World().library.size());
  const std::vector<std::string> ids(info.cad_library().cad_ids().begin(),
                                     info.cad_library().cad_ids().end());
  EXPECT_EQ(ids, World().library.ids());
  EXPECT_EQ(info.limits().max_inflight(), static_cast<uint32_t>(kTestMaxInflight));
  EXPECT_EQ(info.limits().max_scan_points(), kTestMaxScanPoints);
  EXPECT_EQ(info.limits().workers(), static_cast<uint32_t>(kTestWorkers));
}

TEST(Registration, CppClientListsInfoAndHealth) {
  const ProcessResult list = RunProcess({R3PM_CLIENT_BINARY, "--server", SharedAddress(), "list"});
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, ::testing::HasSubstr("square_peg"));
  // Each line ends with the part's verified symmetry, as the library found it.
  for (const std::string& id : World().library.ids()) {
    const SelfSymmetry& symmetry = World().library.Get(id).symmetry;
    const std::string words =
        symmetry.revolution_axis          ? "turned about ("
        : symmetry.transforms.size() == 1 ? "no symmetry"
        : symmetry.transforms.empty()
            ? "symmetry not determined"
            : "symmetry " + std::to_string(symmetry.transforms.size()) + " rotations";
    const size_t line = list.out.find(id + "  ");
    ASSERT_NE(line, std::string::npos) << id;
    EXPECT_NE(list.out.substr(line, list.out.find('\n', line) - line).find(words),
              std::string::npos)
        << id << ": " << words;
  }
  const ProcessResult info =
      RunProcess({R3PM_CLIENT_BINARY, "--server", SharedAddress(), "--json", "info"});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(nlohmann::json::parse(info.out).at("model_version"), "test-seed-3");
  const ProcessResult health =
      RunProcess({R3PM_CLIENT_BINARY, "--server", SharedAddress(), "health"});
  EXPECT_EQ(health.exit_code, 0) << health.err;
  EXPECT_THAT(health.out, ::testing::HasSubstr("SERVING"));
}

}  // namespace
}  // namespace r3pm::testing

#ifdef R3PM_TEST_REFLECTION
#include "src/proto/grpc/reflection/v1alpha/reflection.grpc.pb.h"

namespace r3pm::testing {
namespace {

TEST(Registration, ReflectionListsTheServices) {
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(
      grpc::CreateChannel(SharedAddress(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  ASSERT_TRUE(stream->Write(request));
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  ASSERT_TRUE(stream->Read(&response));
  std::vector<std::string> services;
  for (const auto& s : response.list_services_response().service()) services.push_back(s.name());
  EXPECT_THAT(services, ::testing::Contains("r3pm.v1.Registration"));
  // The API's descriptors are served too, so generic tools can call it.
  request.set_file_containing_symbol("r3pm.v1.Registration");
  ASSERT_TRUE(stream->Write(request));
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_GT(response.file_descriptor_response().file_descriptor_proto_size(), 0);
  stream->WritesDone();
  while (stream->Read(&response)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

}  // namespace
}  // namespace r3pm::testing
#endif
