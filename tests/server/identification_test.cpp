// IdentifyPart through the shared in-process server: the sample scan is found to
// be the bracket, registered as the offline Registrar registers it; a list of
// other parts leaves it unknown; every bad header gets its status and a message
// naming the problem, and the server goes on serving; the call is counted and
// logged; the Python client identifies through it too.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "client/scan_upload.h"
#include "process.h"
#include "server/request_log.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

// Generous for any test machine (the server's default is 400 ms): every
// shortlisted candidate is registered, so the answer does not depend on speed.
constexpr double kIdentificationBudgetMs = 60000;

v1::ScanHeader IdentifyHeader(const std::vector<std::string>& candidates = {},
                              const std::string& request_id = "", uint64_t seed = 0) {
  v1::ScanHeader header;
  header.set_request_id(request_id);
  header.mutable_options()->set_seed(seed);
  for (const std::string& id : candidates) header.add_candidate_cad_ids(id);
  header.mutable_identification()->set_budget_ms(kIdentificationBudgetMs);
  return header;
}

// One IdentifyPart call: the scan in chunks of 1000 points, as a client sends it.
grpc::Status Identify(const v1::ScanHeader& header, const Points& points,
                      v1::IdentificationResult* result) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  auto writer = stub->IdentifyPart(&context, result);
  client::ForEachScanChunk(header, points, 1000,
                           [&](const v1::ScanChunk& chunk) { return writer->Write(chunk); });
  writer->WritesDone();
  return writer->Finish();
}

Eigen::Matrix4d ToMatrix(const v1::Transform& t) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = t.matrix(4 * r + c);
  return m;
}

double RotationDegrees(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return std::acos(std::clamp((r.trace() - 1) / 2, -1.0, 1.0)) * 180.0 / M_PI;
}

double TranslationDistance(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}

// The registered candidate's pose is the offline registration's, within margins:
// both search the same starts from the same seed, but an identification's
// registration runs against its own deadline and thread count.
void ExpectCloseToOffline(const v1::IdentificationCandidate& served,
                          const RegistrationResult& offline, double diagonal) {
  ASSERT_EQ(served.transform().matrix_size(), 16);
  const Eigen::Matrix4d t = ToMatrix(served.transform());
  EXPECT_LT(RotationDegrees(t, offline.transform), 2.0) << "served\n"
                                                        << t << "\noffline\n"
                                                        << offline.transform;
  EXPECT_LT(TranslationDistance(t, offline.transform), 0.02 * diagonal);
  EXPECT_NEAR(served.score(), offline.verdict.score, 0.05);
  EXPECT_NEAR(served.fitness(), offline.quality.fitness, 0.05);
}

TEST(Identification, TheSampleScanIsTheBracketRegisteredAsOffline) {
  v1::IdentificationResult result;
  const grpc::Status status =
      Identify(IdentifyHeader({}, "identify-1", 5), World().scan.points, &result);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(result.cad_id(), World().cad_id);
  EXPECT_EQ(result.request_id(), "identify-1");
  EXPECT_EQ(result.model_version(), "test-seed-3");
  EXPECT_EQ(result.unit(), v1::LENGTH_UNIT_MILLIMETRE);
  EXPECT_EQ(result.points_received(), static_cast<uint64_t>(World().scan.size()));
  // Every model of the library is accounted for, once.
  std::vector<std::string> ids;
  for (const auto& c : result.candidates()) ids.push_back(c.cad_id());
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, World().library.ids());

  ASSERT_GT(result.candidates_size(), 0);
  const v1::IdentificationCandidate& best = result.candidates(0);
  EXPECT_EQ(best.cad_id(), World().cad_id);
  EXPECT_EQ(best.stage(), v1::CANDIDATE_STAGE_REGISTERED);
  EXPECT_EQ(best.verdict(), v1::VERDICT_STATUS_ALIGNED);
  EXPECT_TRUE(best.failure().empty()) << best.failure();
  const CadModel& cad = World().library.Get(World().cad_id);
  ExpectCloseToOffline(best, OfflineResult(World().scan, World().cad_id, 5),
                       cad.bounding_box_diagonal);
  // Registered candidates come first, best score first; the rest carry none.
  bool registered = true;
  double previous = std::numeric_limits<double>::infinity();
  for (const auto& c : result.candidates()) {
    if (c.stage() != v1::CANDIDATE_STAGE_REGISTERED) {
      registered = false;
      EXPECT_EQ(c.transform().matrix_size(), 0) << c.cad_id();
      continue;
    }
    EXPECT_TRUE(registered) << c.cad_id() << " registered after an unregistered candidate";
    EXPECT_LE(c.score(), previous) << c.cad_id();
    previous = c.score();
  }
  EXPECT_GE(result.total_ms(), result.register_ms());
  EXPECT_GE(result.register_ms(), 0);
  EXPECT_GE(result.prune_ms(), 0);
}

TEST(Identification, OtherPartsLeaveTheScanUnknown) {
  v1::IdentificationResult result;
  const grpc::Status status = Identify(IdentifyHeader({"flange", "shaft"}, "identify-others"),
                                       World().scan.points, &result);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(result.cad_id(), "");
  ASSERT_EQ(result.candidates_size(), 2);
  std::set<std::string> ids;
  for (const auto& c : result.candidates()) {
    ids.insert(c.cad_id());
    // Neither explains the bracket's scan.
    if (c.stage() == v1::CANDIDATE_STAGE_REGISTERED) {
      EXPECT_NE(c.verdict(), v1::VERDICT_STATUS_ALIGNED) << c.cad_id() << " score " << c.score();
    }
  }
  EXPECT_EQ(ids, (std::set<std::string>{"flange", "shaft"}));
}

#ifndef R3PM_TEST_SERVER_BINARY_MODE  // reads the in-process server's log
TEST(Identification, TheCallIsCountedAndLogged) {
  const auto scrape = [] {
    return MetricsScrape(HttpGet(SharedServer().metrics_port(), "/metrics"));
  };
  const MetricsScrape before = scrape();
  // The shared server logs at warn; a successful call's line is at info.
  server::ConfigureLogging(server::LogFormat::kText, "info");
  ::testing::internal::CaptureStdout();
  v1::IdentificationResult result;
  const grpc::Status ok =
      Identify(IdentifyHeader({World().cad_id}, "identify-logged"), World().scan.points, &result);
  const grpc::Status unknown = Identify(IdentifyHeader({"turbine_blade"}, "identify-unknown-id"),
                                        World().scan.points, &result);
  spdlog::get("request")->flush();
  spdlog::default_logger()->flush();
  std::fflush(stdout);
  const std::string log = ::testing::internal::GetCapturedStdout();
  server::ConfigureLogging(server::LogFormat::kText, "warn");
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::NOT_FOUND);

  const MetricsScrape after = scrape();
  const auto counted = [&](const char* code) {
    const std::map<std::string, std::string> labels = {{"method", "IdentifyPart"}, {"code", code}};
    return after.Value("r3pm_requests_total", labels) - before.Value("r3pm_requests_total", labels);
  };
  EXPECT_EQ(counted("OK"), 1);
  EXPECT_EQ(counted("NOT_FOUND"), 1);
  // One line each, naming the method, the request and what was found or wrong.
  const auto line_of = [&](const std::string& request_id) {
    const size_t at = log.find(request_id);
    if (at == std::string::npos) return std::string();
    const size_t begin = log.rfind('\n', at) == std::string::npos ? 0 : log.rfind('\n', at) + 1;
    return log.substr(begin, log.find('\n', at) - begin);
  };
  const std::string found = line_of("identify-logged");
  EXPECT_THAT(found, HasSubstr("IdentifyPart")) << log;
  EXPECT_THAT(found, HasSubstr(World().cad_id));
  EXPECT_THAT(found, HasSubstr("identified"));
  const std::string refused = line_of("identify-unknown-id");
  EXPECT_THAT(refused, HasSubstr("NOT_FOUND")) << log;
  EXPECT_THAT(refused, HasSubstr("turbine_blade"));
}
#endif

class IdentificationErrors : public ::testing::Test {
 protected:
  // After every bad request a good one still succeeds.
  void TearDown() override {
    QuickRequest good = AfterErrorRequest();
    good.header.clear_cad_id();  // IdentifyPart names the part itself
    good.header.add_candidate_cad_ids("square_peg");
    v1::IdentificationResult result;
    const grpc::Status status = Identify(good.header, good.scan.points, &result);
    EXPECT_TRUE(status.ok()) << "server stopped serving: " << status.error_message();
  }
  static void ExpectStatus(const v1::ScanHeader& header, grpc::StatusCode code,
                           const std::string& mentions) {
    v1::IdentificationResult result;
    const grpc::Status status = Identify(header, World().scan.points, &result);
    EXPECT_EQ(status.error_code(), code) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(mentions));
  }
};

TEST_F(IdentificationErrors, ACadIdInTheHeaderIsInvalidArgument) {
  v1::ScanHeader header = IdentifyHeader();
  header.set_cad_id(World().cad_id);
  ExpectStatus(header, grpc::StatusCode::INVALID_ARGUMENT, "header.cad_id");
}

TEST_F(IdentificationErrors, AnEmptyCandidateIdIsInvalidArgument) {
  ExpectStatus(IdentifyHeader({"flange", ""}), grpc::StatusCode::INVALID_ARGUMENT, "empty");
}

TEST_F(IdentificationErrors, ADuplicateCandidateIsInvalidArgumentNamingIt) {
  ExpectStatus(IdentifyHeader({"flange", "shaft", "flange"}), grpc::StatusCode::INVALID_ARGUMENT,
               "'flange'");
}

TEST_F(IdentificationErrors, AnUnknownCandidateIsNotFoundNamingIt) {
  ExpectStatus(IdentifyHeader({"flange", "turbine_blade"}), grpc::StatusCode::NOT_FOUND,
               "turbine_blade");
}

TEST_F(IdentificationErrors, OutOfRangeOptionsAreInvalidArgumentNamingTheField) {
  for (const int shortlist : {-1, 100000}) {
    v1::ScanHeader header = IdentifyHeader();
    header.mutable_identification()->set_shortlist(shortlist);
    ExpectStatus(header, grpc::StatusCode::INVALID_ARGUMENT, "shortlist");
  }
  for (const double budget : {std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::infinity(), -5.0, 1e9}) {
    v1::ScanHeader header = IdentifyHeader();
    header.mutable_identification()->set_budget_ms(budget);
    ExpectStatus(header, grpc::StatusCode::INVALID_ARGUMENT, "budget_ms");
  }
  // The candidates' registration options are checked as Register checks them.
  v1::ScanHeader header = IdentifyHeader();
  header.mutable_options()->set_iterations(1000);
  ExpectStatus(header, grpc::StatusCode::INVALID_ARGUMENT, "iterations");
}

// The Python client's `identify` through the real server, as a user runs it.
TEST(Identification, PythonClientIdentifiesTheSampleScan) {
  if (std::string(R3PM_PYTHON).empty()) GTEST_SKIP() << "no /usr/bin/python3 with grpc_tools";
  const std::string budget = std::to_string(static_cast<int>(kIdentificationBudgetMs));
  const ProcessResult run =
      RunProcess({R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server",
                  SharedAddress(), "identify", "--json", "--identification-budget-ms", budget,
                  "--seed", "5", "--request-id", "py-identify", World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto json = nlohmann::json::parse(run.out);
  EXPECT_EQ(json.at("cad_id"), World().cad_id);
  EXPECT_EQ(json.at("request_id"), "py-identify");
  const auto& best = json.at("candidates").at(0);
  EXPECT_EQ(best.at("cad_id"), World().cad_id);
  EXPECT_EQ(best.at("stage"), "registered");
  EXPECT_EQ(best.at("verdict"), "aligned");
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t(r, c) = best.at("transform").at(r).at(c).get<double>();
  const RegistrationResult offline = OfflineResult(World().scan, World().cad_id, 5);
  EXPECT_LT(RotationDegrees(t, offline.transform), 2.0);
  EXPECT_LT(TranslationDistance(t, offline.transform),
            0.02 * World().library.Get(World().cad_id).bounding_box_diagonal);
  for (const char* key : {"prune", "register", "total"})
    EXPECT_GE(json.at("times_ms").at(key).get<double>(), 0) << key;

  // Other parts: unknown, null in JSON; a bad list: the server's status, exit 1.
  const ProcessResult others =
      RunProcess({R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server",
                  SharedAddress(), "--json", "identify", "--candidates", "flange,shaft",
                  "--identification-budget-ms", budget, World().scan_path.string()},
                 {"PYTHONPATH=" R3PM_PYTHON_PATH});
  ASSERT_EQ(others.exit_code, 0) << others.err;
  EXPECT_TRUE(nlohmann::json::parse(others.out).at("cad_id").is_null()) << others.out;
  const ProcessResult bad = RunProcess(
      {R3PM_PYTHON, R3PM_SOURCE_DIR "/client/python/r3pm_client.py", "--server", SharedAddress(),
       "identify", "--candidates", "flange,turbine_blade", World().scan_path.string()},
      {"PYTHONPATH=" R3PM_PYTHON_PATH});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("NOT_FOUND"));
  EXPECT_THAT(bad.err, HasSubstr("turbine_blade"));
}

}  // namespace
}  // namespace r3pm::testing
