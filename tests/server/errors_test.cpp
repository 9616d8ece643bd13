// Every way a request can be wrong gets its status code and a message naming the
// problem, and the server goes on serving afterwards.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <functional>
#include <future>
#include <limits>
#include <thread>

#include "client/scan_upload.h"
#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

std::string Bytes(const Points& points) {
  return std::string(reinterpret_cast<const char*>(points.data()),
                     static_cast<size_t>(points.size()) * sizeof(float));
}

// Sends `chunks` as one Register call and returns its status.
grpc::Status SendRaw(const std::vector<v1::ScanChunk>& chunks) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::RegistrationResult result;
  auto writer = stub->Register(&context, &result);
  for (const auto& chunk : chunks)
    if (!writer->Write(chunk)) break;
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status Register(const v1::ScanHeader& header, const Points& points) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::RegistrationResult result;
  return client::RegisterScan(*stub, context, header, points, &result);
}

class RequestErrors : public ::testing::Test {
 protected:
  // After every bad request a good one still succeeds.
  void TearDown() override {
    const QuickRequest good = AfterErrorRequest();
    const grpc::Status status = Register(good.header, good.scan.points);
    EXPECT_TRUE(status.ok()) << "server stopped serving: " << status.error_message();
  }
  static void ExpectStatus(const grpc::Status& status, grpc::StatusCode code,
                           const std::string& mentions) {
    EXPECT_EQ(status.error_code(), code) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(mentions));
  }
};

TEST_F(RequestErrors, UnknownCadIdIsNotFoundNamingIt) {
  ExpectStatus(Register(Header("turbine_blade"), World().scan.points), grpc::StatusCode::NOT_FOUND,
               "turbine_blade");
}

TEST_F(RequestErrors, OverlongIdsAreInvalidArgumentNamingTheField) {
  ExpectStatus(Register(Header(std::string(9000, 'x')), World().scan.points),
               grpc::StatusCode::INVALID_ARGUMENT,
               "header.cad_id has 9000 characters; at most 256");
  ExpectStatus(Register(Header(World().cad_id, std::string(5000, 'r')), World().scan.points),
               grpc::StatusCode::INVALID_ARGUMENT, "header.request_id has 5000 characters");
  // At the limit an unknown id is NOT_FOUND, echoed in part.
  const grpc::Status status = Register(Header(std::string(256, 'y')), World().scan.points);
  ExpectStatus(status, grpc::StatusCode::NOT_FOUND, "(256 characters)");
  EXPECT_LT(status.error_message().size(), 1000u);
}

TEST_F(RequestErrors, AnIdThatIsNotUtf8IsInvalidArgumentSayingSo) {
  // proto3 strings must be UTF-8: the server's gRPC cannot parse the message
  // and drops it, so the call ends without a header.
  v1::ScanChunk chunk;
  chunk.mutable_header()->set_cad_id("angle_bracket\xff\xfe");
  chunk.set_points_xyz(Bytes(World().scan.points.leftCols(100)));
  ExpectStatus(SendRaw({chunk}), grpc::StatusCode::INVALID_ARGUMENT, "not valid UTF-8");
}

TEST_F(RequestErrors, EmptyCadIdIsInvalidArgument) {
  ExpectStatus(Register(Header(""), World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "cad_id");
}

TEST_F(RequestErrors, MissingHeaderIsInvalidArgument) {
  v1::ScanChunk chunk;
  chunk.set_points_xyz(Bytes(World().scan.points));
  ExpectStatus(SendRaw({chunk}), grpc::StatusCode::INVALID_ARGUMENT, "missing header");
}

TEST_F(RequestErrors, NoMessageAtAllIsInvalidArgument) {
  ExpectStatus(SendRaw({}), grpc::StatusCode::INVALID_ARGUMENT, "missing header");
}

TEST_F(RequestErrors, RepeatedHeaderIsInvalidArgument) {
  v1::ScanChunk first, second;
  *first.mutable_header() = Header(World().cad_id);
  first.set_points_xyz(Bytes(World().scan.points.leftCols(100)));
  *second.mutable_header() = Header(World().cad_id);
  ExpectStatus(SendRaw({first, second}), grpc::StatusCode::INVALID_ARGUMENT, "repeated header");
}

TEST_F(RequestErrors, EmptyScanIsInvalidArgument) {
  ExpectStatus(Register(Header(World().cad_id), Points(3, 0)), grpc::StatusCode::INVALID_ARGUMENT,
               "empty scan");
}

TEST_F(RequestErrors, TooFewValidPointsIsInvalidArgument) {
  Points points = World().scan.points.leftCols(40);
  points.rightCols(30).setConstant(std::numeric_limits<float>::quiet_NaN());
  ExpectStatus(Register(Header(World().cad_id), points), grpc::StatusCode::INVALID_ARGUMENT,
               "valid points");
}

TEST_F(RequestErrors, BytesThatAreNotWholePointsAreInvalidArgument) {
  v1::ScanChunk chunk;
  *chunk.mutable_header() = Header(World().cad_id);
  chunk.set_points_xyz(Bytes(World().scan.points.leftCols(100)) + "abcde");
  ExpectStatus(SendRaw({chunk}), grpc::StatusCode::INVALID_ARGUMENT, "multiple of 12");
}

TEST_F(RequestErrors, TruncatedScanIsInvalidArgument) {
  v1::ScanHeader header = Header(World().cad_id);
  header.set_expected_points(static_cast<uint64_t>(World().scan.size()) + 10);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "truncated");
}

TEST_F(RequestErrors, MessageAfterEndOfScanIsInvalidArgument) {
  v1::ScanChunk first, second;
  *first.mutable_header() = Header(World().cad_id);
  first.set_points_xyz(Bytes(World().scan.points));
  first.set_end_of_scan(true);
  second.set_points_xyz(Bytes(World().scan.points.leftCols(10)));
  ExpectStatus(SendRaw({first, second}), grpc::StatusCode::INVALID_ARGUMENT, "end_of_scan");
}

TEST_F(RequestErrors, OutOfRangeOptionsAreInvalidArgumentNamingTheOption) {
  v1::ScanHeader header = Header(World().cad_id);
  header.mutable_options()->set_iterations(1000);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "iterations");
  header = Header(World().cad_id);
  header.mutable_options()->set_tolerance(-1.0);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "tolerance");
  header = Header(World().cad_id);
  header.mutable_options()->set_refine(static_cast<v1::FineMethod>(42));
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT, "refine");
  header = Header(World().cad_id);
  header.set_unit(static_cast<v1::LengthUnit>(9));
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT, "unit");
}

TEST_F(RequestErrors, BadHypothesisOptionsAreInvalidArgumentNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto expect = [&](const std::function<void(v1::RegistrationOptions&)>& set,
                          const char* field) {
    v1::ScanHeader header = Header(World().cad_id);
    set(*header.mutable_options());
    ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT, field);
  };
  expect([](v1::RegistrationOptions& o) { o.mutable_hypotheses()->set_budget_ms(-5); },
         "budget_ms");
  expect([](v1::RegistrationOptions& o) { o.mutable_hypotheses()->set_budget_ms(1e9); },
         "budget_ms");
  expect([&](v1::RegistrationOptions& o) { o.mutable_hypotheses()->set_budget_ms(nan); },
         "budget_ms");
  expect([](v1::RegistrationOptions& o) { o.mutable_hypotheses()->set_accept_score(1.5); },
         "accept_score");
  expect([&](v1::RegistrationOptions& o) { o.mutable_hypotheses()->set_ambiguity_margin(nan); },
         "ambiguity_margin");
  expect(
      [](v1::RegistrationOptions& o) {
        o.mutable_hypotheses()->add_sources(static_cast<v1::HypothesisSource>(42));
      },
      "options.hypotheses.sources[0]");
  expect([&](v1::RegistrationOptions& o) { o.mutable_sensor_position()->set_y(nan); },
         "sensor_position");
  // In range, they are used: the estimate alone probes one start.
  v1::ScanHeader header = Header(World().cad_id);
  header.mutable_options()->mutable_hypotheses()->add_sources(v1::HYPOTHESIS_SOURCE_NETWORK);
  v1::RegistrationResult result;
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  ASSERT_TRUE(
      client::RegisterScan(*stub, context, header, World().scan.points, &result, 1000).ok());
  EXPECT_EQ(result.hypotheses().tried(), 1u);
  EXPECT_EQ(result.hypotheses().winner(), v1::HYPOTHESIS_SOURCE_NETWORK);
  EXPECT_NE(result.verdict().status(), v1::VERDICT_STATUS_UNSPECIFIED);
}

TEST_F(RequestErrors, BadInitialGuessIsInvalidArgument) {
  v1::ScanHeader header = Header(World().cad_id);
  for (int i = 0; i < 12; ++i) header.mutable_options()->mutable_initial_guess()->add_matrix(0);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "expected 16");
  header = Header(World().cad_id);
  for (int i = 0; i < 16; ++i) header.mutable_options()->mutable_initial_guess()->add_matrix(2.0);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "rigid transform");
}

TEST_F(RequestErrors, HugeFiniteCoordinatesAreInvalidArgumentAndTheServerLives) {
  // Finite floats whose squares overflow: once a crash inside GICP's covariances.
  for (const float factor : {1e22f, 1e25f, 1e30f}) {
    const Points scaled = World().scan.points * factor;
    for (const v1::CoarseMethod coarse : {v1::COARSE_METHOD_R3PM, v1::COARSE_METHOD_NONE}) {
      v1::ScanHeader header = Header(World().cad_id);
      header.mutable_options()->set_coarse_method(coarse);
      ExpectStatus(Register(header, scaled), grpc::StatusCode::INVALID_ARGUMENT, "scan geometry");
    }
  }
  Points outliers = World().scan.points;
  outliers.leftCols(10).setConstant(3e38f);
  ExpectStatus(Register(Header(World().cad_id), outliers), grpc::StatusCode::INVALID_ARGUMENT,
               "from their centroid");
}

TEST_F(RequestErrors, DegenerateScansAreInvalidArgumentNamingTheShape) {
  const Points one_point = World().scan.points.col(0).replicate(1, 2000);
  ExpectStatus(Register(Header(World().cad_id), one_point), grpc::StatusCode::INVALID_ARGUMENT,
               "coincide");
  ExpectStatus(Register(Header(World().cad_id), World().scan.points * 1e-30f),
               grpc::StatusCode::INVALID_ARGUMENT, "coincide");
  Points line(3, 500);
  for (Eigen::Index i = 0; i < line.cols(); ++i)
    line.col(i) = Eigen::Vector3f(1, 2, 3) * static_cast<float>(i) * 0.1f;
  ExpectStatus(Register(Header(World().cad_id), line), grpc::StatusCode::INVALID_ARGUMENT,
               "on a line");
}

TEST_F(RequestErrors, FewerPointsThanGicpNeedsIsOneClearMessage) {
  for (const Eigen::Index n : {15, 16, 19}) {
    ExpectStatus(Register(Header(World().cad_id), World().scan.points.leftCols(n)),
                 grpc::StatusCode::INVALID_ARGUMENT, "at least 20 are needed");
  }
}

TEST_F(RequestErrors, ToleranceLargerThanThePartIsInvalidArgument) {
  v1::ScanHeader header = Header(World().cad_id);
  header.mutable_options()->set_tolerance(1e39);
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "tolerance");
}

TEST_F(RequestErrors, InitialGuessFarOffIsInvalidArgument) {
  v1::ScanHeader header = Header(World().cad_id);
  Eigen::Matrix4d guess = Eigen::Matrix4d::Identity();
  guess(0, 3) = 1e300;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      header.mutable_options()->mutable_initial_guess()->add_matrix(guess(r, c));
  ExpectStatus(Register(header, World().scan.points), grpc::StatusCode::INVALID_ARGUMENT,
               "initial guess");
}

TEST_F(RequestErrors, MoreThanThePointLimitIsResourceExhausted) {
  const PointCloud big = MakeScan(World().cad_id, Eigen::Matrix4d::Identity(),
                                  static_cast<Eigen::Index>(kTestMaxScanPoints) + 1, 2);
  ExpectStatus(Register(Header(World().cad_id), big.points), grpc::StatusCode::RESOURCE_EXHAUSTED,
               std::to_string(kTestMaxScanPoints));
}

TEST_F(RequestErrors, OversizedMessageIsResourceExhausted) {
  // One message of 100k points (1.2 MB) against the 1 MiB limit: gRPC refuses it.
  const PointCloud big = MakeScan(World().cad_id, Eigen::Matrix4d::Identity(), 100'000, 2);
  v1::ScanChunk chunk;
  *chunk.mutable_header() = Header(World().cad_id);
  chunk.set_points_xyz(Bytes(big.points));
  ExpectStatus(SendRaw({chunk}), grpc::StatusCode::RESOURCE_EXHAUSTED, "larger than max");
}

TEST_F(RequestErrors, ShortDeadlineIsDeadlineExceededAndTheServerNoticesIt) {
  const auto before = MetricsScrape(HttpGet(SharedServer().metrics_port(), "/metrics"));
  const std::map<std::string, std::string> labels = {{"method", "Register"},
                                                     {"code", "DEADLINE_EXCEEDED"}};
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(150));
  v1::ScanHeader header = Header(World().cad_id);
  header.mutable_options()->set_iterations(20);  // far longer than the deadline
  header.mutable_options()->set_points(2048);
  v1::RegistrationResult result;
  const PointCloud scan = MakeScan(World().cad_id, World().scan_pose, 20'000, 4);
  const grpc::Status status = client::RegisterScan(*stub, context, header, scan.points, &result);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  // The server gives up at the next stage boundary and counts it as such.
  double counted = 0;
  for (int i = 0; i < 100 && counted == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    counted = MetricsScrape(HttpGet(SharedServer().metrics_port(), "/metrics"))
                  .Value("r3pm_requests_total", labels) -
              before.Value("r3pm_requests_total", labels);
  }
  EXPECT_EQ(counted, 1);
}

TEST_F(RequestErrors, OverTheInflightLimitIsResourceExhaustedWithARetryPushback) {
  // kTestMaxInflight complete scans that take seconds each hold every slot (two
  // run, the rest wait in the queue); the next complete scan is refused.
  std::vector<std::future<grpc::Status>> heavy;
  for (int i = 0; i < kTestMaxInflight; ++i) {
    heavy.push_back(std::async(std::launch::async, [i] {
      auto stub = NewStub(SharedAddress());
      grpc::ClientContext context;
      v1::ScanHeader header = Header(World().cad_id, "holding-" + std::to_string(i));
      // A large network pass holds the slot; a short hypotheses budget keeps it to
      // seconds on a sanitized build too.
      header.mutable_options()->set_iterations(20);
      header.mutable_options()->set_points(2048);
      header.mutable_options()->mutable_hypotheses()->set_budget_ms(200);
      v1::RegistrationResult result;
      return client::RegisterScan(*stub, context, header, World().scan.points, &result);
    }));
  }
  const auto metrics_port = SharedServer().metrics_port();
  double inflight = 0;
  for (int i = 0; i < 500 && inflight < kTestMaxInflight; ++i) {
    inflight = MetricsScrape(HttpGet(metrics_port, "/metrics")).Value("r3pm_inflight_requests");
    if (inflight < kTestMaxInflight) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(inflight, kTestMaxInflight);
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  v1::RegistrationResult result;
  ExpectStatus(
      client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result),
      grpc::StatusCode::RESOURCE_EXHAUSTED, "in flight");
  const auto pushback = client::RetryPushback(context);
  ASSERT_TRUE(pushback.has_value()) << "no grpc-retry-pushback-ms trailer";
  EXPECT_GE(pushback->count(), 10);
  EXPECT_LE(pushback->count(), 10'000);
  for (auto& call : heavy) EXPECT_TRUE(call.get().ok());
}

}  // namespace
}  // namespace r3pm::testing
