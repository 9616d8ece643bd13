// `r3pm-client load` against real servers on loopback: the counts it reports add
// up and match what the servers saw, errors are counted by status code, bounds
// are required, and round_robin spreads calls over several targets.

#include "client/load_generator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

const std::map<std::string, std::string> kRegisterOk = {{"method", "Register"}, {"code", "OK"}};

double RegisterOkCount(int metrics_port) {
  return MetricsScrape(HttpGet(metrics_port, "/metrics")).Value("r3pm_requests_total", kRegisterOk);
}

ProcessResult Load(const std::string& target, std::vector<std::string> args,
                   const std::string& cad_id = World().cad_id) {
  std::vector<std::string> argv = {
      R3PM_CLIENT_BINARY, "--server", target, "load", "--cad", cad_id, World().scan_path.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProcess(argv);
}

// Every key of the documented JSON report, and the counts consistent.
void ExpectConsistentReport(const nlohmann::json& r) {
  for (const char* key : {"requests", "succeeded", "failed", "errors", "duration_s",
                          "throughput_rps", "latency_ms"}) {
    EXPECT_TRUE(r.contains(key)) << key;
  }
  EXPECT_EQ(r.at("requests").get<int64_t>(),
            r.at("succeeded").get<int64_t>() + r.at("failed").get<int64_t>());
  int64_t errors = 0;
  for (const auto& [code, n] : r.at("errors").items()) errors += n.get<int64_t>();
  EXPECT_EQ(errors, r.at("failed").get<int64_t>());
  const auto& latency = r.at("latency_ms");
  if (r.at("requests").get<int64_t>() == 0) return;
  EXPECT_LE(latency.at("p50").get<double>(), latency.at("p90").get<double>());
  EXPECT_LE(latency.at("p90").get<double>(), latency.at("p99").get<double>());
  EXPECT_LE(latency.at("p99").get<double>(), latency.at("max").get<double>());
  EXPECT_LE(latency.at("mean").get<double>(), latency.at("max").get<double>());
  EXPECT_GT(r.at("duration_s").get<double>(), 0);
  EXPECT_NEAR(r.at("throughput_rps").get<double>() * r.at("duration_s").get<double>(),
              r.at("requests").get<double>(), 1e-6);
}

TEST(LoadGenerator, ClosedLoopReportsEveryRequestTheServerServed) {
  const double before = RegisterOkCount(SharedServer().metrics_port());
  const ProcessResult run =
      Load(SharedAddress(), {"--requests", "6", "--concurrency", "2", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto report = nlohmann::json::parse(run.out);
  ExpectConsistentReport(report);
  EXPECT_EQ(report.at("mode"), "closed-loop");
  EXPECT_EQ(report.at("concurrency"), 2);
  EXPECT_FALSE(report.contains("rate"));
  EXPECT_EQ(report.at("requests"), 6);
  EXPECT_EQ(report.at("succeeded"), 6);
  EXPECT_EQ(report.at("failed"), 0);
  EXPECT_TRUE(report.at("errors").empty());
  EXPECT_EQ(RegisterOkCount(SharedServer().metrics_port()) - before, 6);
}

TEST(LoadGenerator, TextReportShowsThroughputAndPercentiles) {
  const ProcessResult run = Load(SharedAddress(), {"--requests", "2"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("2 (2 succeeded, 0 failed)"));
  EXPECT_THAT(run.out, HasSubstr("requests/s"));
  EXPECT_THAT(run.out, HasSubstr("p50"));
  EXPECT_THAT(run.out, HasSubstr("p99"));
}

TEST(LoadGenerator, UnknownCadIsCountedAsNotFound) {
  const ProcessResult run =
      Load(SharedAddress(), {"--requests", "4", "--concurrency", "2", "--json"}, "no_such_part");
  EXPECT_EQ(run.exit_code, 1) << run.err;  // the run completed, some calls failed
  const auto report = nlohmann::json::parse(run.out);
  ExpectConsistentReport(report);
  EXPECT_EQ(report.at("requests"), 4);
  EXPECT_EQ(report.at("succeeded"), 0);
  EXPECT_EQ(report.at("errors"), nlohmann::json({{"NOT_FOUND", 4}}));
}

TEST(LoadGenerator, UnboundedOrContradictoryRunsAreRefused) {
  const ProcessResult unbounded = Load(SharedAddress(), {"--concurrency", "2"});
  EXPECT_EQ(unbounded.exit_code, 2);
  EXPECT_THAT(unbounded.err, HasSubstr("needs a bound"));
  EXPECT_THAT(unbounded.err, HasSubstr("--requests"));
  EXPECT_THAT(unbounded.err, HasSubstr("--duration"));
  EXPECT_TRUE(unbounded.out.empty());

  const ProcessResult both =
      Load(SharedAddress(), {"--requests", "3", "--rate", "5", "--concurrency", "2"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_THAT(both.err, HasSubstr("exclude each other"));

  const ProcessResult negative = Load(SharedAddress(), {"--duration", "-1"});
  EXPECT_EQ(negative.exit_code, 2);
  EXPECT_THAT(negative.err, HasSubstr("--duration"));
}

TEST(LoadGenerator, DurationAloneBoundsAClosedLoopRun) {
  const ProcessResult run = Load(SharedAddress(), {"--duration", "1", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto report = nlohmann::json::parse(run.out);
  ExpectConsistentReport(report);
  EXPECT_EQ(report.at("concurrency"), 1);  // the default without --rate
  EXPECT_GE(report.at("requests").get<int64_t>(), 1);
  EXPECT_EQ(report.at("failed"), 0);
}

TEST(LoadGenerator, OpenLoopStartsEachArrivalDueWithinTheBounds) {
  // Fixed arrivals at 0 and 0.25 s fall inside 0.5 s; the one due at 0.5 s does not.
  const ProcessResult timed =
      Load(SharedAddress(), {"--duration", "0.5", "--rate", "4", "--arrivals", "fixed", "--json"});
  ASSERT_EQ(timed.exit_code, 0) << timed.err;
  const auto report = nlohmann::json::parse(timed.out);
  ExpectConsistentReport(report);
  EXPECT_EQ(report.at("mode"), "open-loop");
  EXPECT_EQ(report.at("rate"), 4.0);
  EXPECT_EQ(report.at("arrivals"), "fixed");
  EXPECT_FALSE(report.contains("concurrency"));
  EXPECT_TRUE(report.contains("late"));
  EXPECT_EQ(report.at("requests").get<int64_t>() + report.at("missed").get<int64_t>(), 2);

  // Counted: exactly that many, however late the sender threads get to them.
  const ProcessResult counted =
      Load(SharedAddress(), {"--requests", "3", "--rate", "50", "--max-inflight", "1", "--json"});
  ASSERT_EQ(counted.exit_code, 0) << counted.err;
  const auto counted_report = nlohmann::json::parse(counted.out);
  ExpectConsistentReport(counted_report);
  EXPECT_EQ(counted_report.at("requests"), 3);
  EXPECT_EQ(counted_report.at("arrivals"), "poisson");
  EXPECT_EQ(counted_report.at("missed"), 0);
}

TEST(LoadGenerator, RoundRobinSpreadsCallsOverEveryTarget) {
  server::R3pmServer second(TestConfig());
  second.Start();
  second.LoadAssets();
  const double first_before = RegisterOkCount(SharedServer().metrics_port());
  const double second_before = RegisterOkCount(second.metrics_port());
  const std::string target =
      "ipv4:" + SharedAddress() + ",127.0.0.1:" + std::to_string(second.port());
  const ProcessResult run =
      Load(target, {"--requests", "10", "--concurrency", "2", "--lb", "round_robin", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(run.out).at("succeeded"), 10);
  const double first = RegisterOkCount(SharedServer().metrics_port()) - first_before;
  const double second_served = RegisterOkCount(second.metrics_port()) - second_before;
  EXPECT_EQ(first + second_served, 10);
  EXPECT_GT(first, 0);
  EXPECT_GT(second_served, 0);
  second.Shutdown(1.0);
}

TEST(LoadGenerator, NearestRankPercentiles) {
  std::vector<double> latencies;
  for (int i = 100; i >= 1; --i) latencies.push_back(i);  // any order
  const client::LatencySummary s = client::SummarizeLatencies(latencies);
  EXPECT_EQ(s.p50, 50);
  EXPECT_EQ(s.p90, 90);
  EXPECT_EQ(s.p99, 99);
  EXPECT_EQ(s.max, 100);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_EQ(client::SummarizeLatencies({7}).p99, 7);
}

TEST(LoadGenerator, SettingsNeedABoundAndOneMode) {
  client::LoadSettings s;
  EXPECT_THAT(client::LoadSettingsProblem(s), HasSubstr("needs a bound"));
  s.requests = 5;
  EXPECT_EQ(client::LoadSettingsProblem(s), "");
  s.rate = 10;
  s.concurrency = 2;
  EXPECT_THAT(client::LoadSettingsProblem(s), HasSubstr("exclude"));
  s.concurrency = 0;
  s.max_inflight = 0;
  EXPECT_THAT(client::LoadSettingsProblem(s), HasSubstr("--max-inflight"));
  s.max_inflight = 4;
  s.requests = client::kMaxLoadRequests + 1;
  EXPECT_THAT(client::LoadSettingsProblem(s), HasSubstr("--requests"));
}

}  // namespace
}  // namespace r3pm::testing
