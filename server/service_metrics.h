#pragma once
// The Prometheus exposition of ARCHITECTURE §7, on its own port. Names follow
// Prometheus conventions: base units (seconds), _total counters, and labels of
// bounded cardinality only (method, code, stage, cad_id of the loaded library).

#include <memory>
#include <string>

#include "r3pm/pipeline/registrar.h"

namespace prometheus {
class Exposer;
class Registry;
}  // namespace prometheus

namespace r3pm::server {

class ServiceMetrics {
 public:
  // Serves /metrics on `address` (host:port; port 0 picks a free one).
  // An empty address keeps the metrics in memory without serving them.
  // Throws r3pm::Error naming the address when it cannot bind.
  explicit ServiceMetrics(const std::string& address);
  ~ServiceMetrics();
  ServiceMetrics(const ServiceMetrics&) = delete;
  ServiceMetrics& operator=(const ServiceMetrics&) = delete;

  // The port /metrics is served on (0 when not served).
  int port() const { return port_; }

  // One finished request (or one scan of a RegisterStream).
  void ObserveRequest(const std::string& method, const char* code, double seconds);
  void ObserveScanPoints(uint64_t points);
  void ObserveStage(const char* stage, double milliseconds);
  void ObserveStages(const StageTimes& times);
  void ObserveFitness(const std::string& cad_id, double fitness);
  // A finished registration's verdict, the source that found it and the starts probed.
  void ObserveVerdict(const char* verdict, const char* winner, int hypotheses);
  void AddInflight(double delta);
  void AddOpenCalls(double delta);
  void CountAuthFailure(const std::string& method);
  void SetCadModelsLoaded(size_t count);
  void SetModelInfo(const std::string& version, const std::string& checksum);

 private:
  struct Families;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<Families> families_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
};

}  // namespace r3pm::server
