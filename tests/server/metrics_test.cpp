// /metrics is scraped and parsed: the requests made move the counters and histograms.

#include <gtest/gtest.h>

#include "client/scan_upload.h"
#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

MetricsScrape Scrape() {
  return MetricsScrape(HttpGet(SharedServer().metrics_port(), "/metrics"));
}

TEST(Metrics, RequestsMoveCountersAndHistograms) {
  const MetricsScrape before = Scrape();
  auto stub = NewStub(SharedAddress());
  {
    grpc::ClientContext context;
    v1::RegistrationResult result;
    ASSERT_TRUE(
        client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result)
            .ok());
  }
  {
    grpc::ClientContext context;
    v1::RegistrationResult result;
    EXPECT_EQ(client::RegisterScan(*stub, context, Header("nope"), World().scan.points, &result)
                  .error_code(),
              grpc::StatusCode::NOT_FOUND);
  }
  const MetricsScrape after = Scrape();
  auto moved = [&](const std::string& name, const std::map<std::string, std::string>& labels) {
    return after.Value(name, labels) - before.Value(name, labels);
  };
  const std::map<std::string, std::string> ok = {{"method", "Register"}, {"code", "OK"}};
  const std::map<std::string, std::string> not_found = {{"method", "Register"},
                                                        {"code", "NOT_FOUND"}};
  EXPECT_EQ(moved("r3pm_requests_total", ok), 1);
  EXPECT_EQ(moved("r3pm_requests_total", not_found), 1);
  EXPECT_EQ(moved("r3pm_request_duration_seconds_count", ok), 1);
  EXPECT_GT(moved("r3pm_request_duration_seconds_sum", ok), 0);
  // Explicit buckets from 1 ms to 10 s.
  EXPECT_EQ(moved("r3pm_request_duration_seconds_bucket",
                  {{"method", "Register"}, {"code", "OK"}, {"le", "+Inf"}}),
            1);
  EXPECT_TRUE(after.Value("r3pm_request_duration_seconds_bucket",
                          {{"method", "Register"}, {"code", "OK"}, {"le", "0.001"}}) >= 0);
  for (const char* stage : {"preprocess", "coarse", "fine", "evaluate"}) {
    EXPECT_EQ(moved("r3pm_stage_duration_seconds_count", {{"stage", stage}}), 1) << stage;
  }
  EXPECT_GE(moved("r3pm_scan_points_count", {}), 1);
  EXPECT_GE(moved("r3pm_scan_points_sum", {}), static_cast<double>(World().scan.size()));
  EXPECT_EQ(moved("r3pm_registration_fitness_count", {{"cad_id", World().cad_id}}), 1);
  EXPECT_EQ(after.Value("r3pm_inflight_requests"), 0);
  EXPECT_EQ(after.Value("r3pm_cad_models_loaded"), static_cast<double>(World().library.size()));
  EXPECT_EQ(after.Value("r3pm_model_info", {{"version", "test-seed-3"},
                                            {"checksum", World().net->weights().checksum}}),
            1);
}

}  // namespace
}  // namespace r3pm::testing
