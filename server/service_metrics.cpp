#include "server/service_metrics.h"

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <string>
#include <vector>

#include "r3pm/common/error.h"

namespace r3pm::server {

namespace {

// 1 ms to 10 s in 1-2.5-5 steps: in-line QC targets tens of milliseconds, a cold
// or oversized request may take seconds.
const prometheus::Histogram::BucketBoundaries kLatencyBuckets = {
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0};
const prometheus::Histogram::BucketBoundaries kPointBuckets = {100, 1e3, 5e3, 1e4, 5e4,
                                                               1e5, 5e5, 1e6, 5e6, 1e7};
// Fitness is a share; the interesting part is near 1.
const prometheus::Histogram::BucketBoundaries kHypothesisBuckets = {1, 2, 4, 8, 16, 32, 64};
const prometheus::Histogram::BucketBoundaries kFitnessBuckets = {0.1, 0.2, 0.3, 0.4,  0.5,  0.6,
                                                                 0.7, 0.8, 0.9, 0.95, 0.99, 1.0};

constexpr int kMetricsThreads = 8;
constexpr int kMetricsRequestTimeoutMs = 2000;

}  // namespace

struct ServiceMetrics::Families {
  prometheus::Family<prometheus::Histogram>& request_duration;
  prometheus::Family<prometheus::Histogram>& stage_duration;
  prometheus::Family<prometheus::Histogram>& scan_points;
  prometheus::Family<prometheus::Histogram>& fitness;
  prometheus::Family<prometheus::Counter>& requests;
  prometheus::Gauge& inflight;
  prometheus::Gauge& open_calls;
  prometheus::Family<prometheus::Counter>& auth_failures;
  prometheus::Gauge& cad_models;
  prometheus::Family<prometheus::Gauge>& model_info;
  prometheus::Family<prometheus::Counter>& verdicts;
  prometheus::Family<prometheus::Counter>& winners;
  prometheus::Family<prometheus::Histogram>& hypotheses;
};

ServiceMetrics::ServiceMetrics(const std::string& address)
    : registry_(std::make_shared<prometheus::Registry>()) {
  using namespace prometheus;
  auto& registry = *registry_;
  families_ = std::make_unique<Families>(Families{
      BuildHistogram()
          .Name("r3pm_request_duration_seconds")
          .Help("Time from a request's first message to its answer, by method and status code")
          .Register(registry),
      BuildHistogram()
          .Name("r3pm_stage_duration_seconds")
          .Help("Time spent in each stage of a registration (receive, queue, preprocess, "
                "coarse, hypotheses, fine, evaluate)")
          .Register(registry),
      BuildHistogram().Name("r3pm_scan_points").Help("Points received per scan").Register(registry),
      BuildHistogram()
          .Name("r3pm_registration_fitness")
          .Help("Fitness (share of scan points within tolerance) of successful registrations")
          .Register(registry),
      BuildCounter()
          .Name("r3pm_requests_total")
          .Help("Requests (RegisterStream: scans) finished, by method and status code")
          .Register(registry),
      BuildGauge()
          .Name("r3pm_inflight_requests")
          .Help("Complete scans queued or running")
          .Register(registry)
          .Add({}),
      BuildGauge()
          .Name("r3pm_open_calls")
          .Help("Register and RegisterStream calls open: uploading, waiting or idle streams")
          .Register(registry)
          .Add({}),
      BuildCounter()
          .Name("r3pm_auth_failures_total")
          .Help("Calls refused for a missing or wrong bearer token, by method")
          .Register(registry),
      BuildGauge()
          .Name("r3pm_cad_models_loaded")
          .Help("CAD models in the loaded library")
          .Register(registry)
          .Add({}),
      BuildGauge()
          .Name("r3pm_model_info")
          .Help("The network weights in use (value 1), by version and checksum")
          .Register(registry),
      BuildCounter()
          .Name("r3pm_verdicts_total")
          .Help("Registrations by verdict (aligned, ambiguous, rejected)")
          .Register(registry),
      BuildCounter()
          .Name("r3pm_hypothesis_wins_total")
          .Help("Registrations by the pose source whose start led to the result")
          .Register(registry),
      BuildHistogram()
          .Name("r3pm_hypotheses_per_request")
          .Help("Pose hypotheses probed per registration")
          .Register(registry),
  });
  if (address.empty()) return;
  try {
    // civetweb serves each connection on one of its threads until the request
    // arrives; with its defaults (2 threads, 30 s) two idle connections would
    // blind every scrape. More threads and a short request timeout keep
    // half-open connections from holding them.
    exposer_ = std::make_unique<Exposer>(std::vector<std::string>{
        "listening_ports", address, "num_threads", std::to_string(kMetricsThreads),
        "request_timeout_ms", std::to_string(kMetricsRequestTimeoutMs)});
  } catch (const std::exception& e) {
    throw Error(ErrorCode::kInvalidArgument,
                "cannot serve metrics on '" + address + "': " + e.what());
  }
  exposer_->RegisterCollectable(registry_);
  const auto ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? 0 : ports.front();
}

ServiceMetrics::~ServiceMetrics() = default;

void ServiceMetrics::ObserveRequest(const std::string& method, const char* code, double seconds) {
  families_->request_duration.Add({{"method", method}, {"code", code}}, kLatencyBuckets)
      .Observe(seconds);
  families_->requests.Add({{"method", method}, {"code", code}}).Increment();
}

void ServiceMetrics::ObserveScanPoints(uint64_t points) {
  families_->scan_points.Add({}, kPointBuckets).Observe(static_cast<double>(points));
}

void ServiceMetrics::ObserveStage(const char* stage, double milliseconds) {
  families_->stage_duration.Add({{"stage", stage}}, kLatencyBuckets).Observe(milliseconds / 1e3);
}

void ServiceMetrics::ObserveStages(const StageTimes& times) {
  ObserveStage("preprocess", times.preprocess_ms);
  ObserveStage("coarse", times.coarse_ms);
  ObserveStage("hypotheses", times.hypotheses_ms);
  ObserveStage("fine", times.fine_ms);
  ObserveStage("evaluate", times.evaluate_ms);
  if (times.inspect_ms > 0) ObserveStage("inspect", times.inspect_ms);  // only when asked for
}

void ServiceMetrics::ObserveFitness(const std::string& cad_id, double fitness) {
  families_->fitness.Add({{"cad_id", cad_id}}, kFitnessBuckets).Observe(fitness);
}

void ServiceMetrics::ObserveVerdict(const char* verdict, const char* winner, int hypotheses) {
  families_->verdicts.Add({{"verdict", verdict}}).Increment();
  families_->winners.Add({{"source", winner}}).Increment();
  families_->hypotheses.Add({}, kHypothesisBuckets).Observe(hypotheses);
}

void ServiceMetrics::AddInflight(double delta) {
  families_->inflight.Increment(delta);
}

void ServiceMetrics::AddOpenCalls(double delta) {
  families_->open_calls.Increment(delta);
}

void ServiceMetrics::CountAuthFailure(const std::string& method) {
  families_->auth_failures.Add({{"method", method}}).Increment();
}

void ServiceMetrics::SetCadModelsLoaded(size_t count) {
  families_->cad_models.Set(static_cast<double>(count));
}

void ServiceMetrics::SetModelInfo(const std::string& version, const std::string& checksum) {
  families_->model_info.Add({{"version", version}, {"checksum", checksum}}).Set(1.0);
}

}  // namespace r3pm::server
