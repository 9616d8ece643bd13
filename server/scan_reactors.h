#pragma once
// The per-call state machines of the two scan-carrying RPCs.

#include <atomic>
#include <mutex>
#include <optional>

#include "server/registration_service.h"
#include "server/scan_assembler.h"

namespace r3pm::server {

// Register and IdentifyPart: read one scan, run it on a worker, answer once.
// The header is checked as soon as it arrives, so an unknown cad_id fails
// before the upload. `Response` is the call's answer (v1::RegistrationResult or
// v1::IdentificationResult); the service's overloads for it do the work.
template <typename Response>
class SingleScanReactor final : public grpc::ServerReadReactor<v1::ScanChunk> {
 public:
  SingleScanReactor(RegistrationServiceImpl& service, grpc::CallbackServerContext* context,
                    Response* response);
  void OnReadDone(bool ok) override;
  void OnDone() override;

 private:
  static const char* Method();
  void Complete(const grpc::Status& status);

  RegistrationServiceImpl& service_;
  grpc::CallbackServerContext* context_;
  Response* response_;
  bool admitted_ = false;  // counted among its client's open calls
  std::string client_;     // the client's address, as Admit counted it
  bool reserved_ = false;  // holds an in-flight slot
  std::shared_ptr<WatchedUpload> upload_;
  std::atomic<bool> completed_{false};
  v1::ScanChunk chunk_;
  ScanAssembler assembler_;
  bool scan_ended_ = false;  // end_of_scan seen: nothing may follow
  uint64_t points_ = 0;
  ScanJob job_;
};
using RegisterReactor = SingleScanReactor<v1::RegistrationResult>;
using IdentifyReactor = SingleScanReactor<v1::IdentificationResult>;

// RegisterStream: scan after scan on one stream. One scan runs at a time and
// results are written in order; while it runs the next scan is read ahead, and
// reading pauses when that one is complete too (backpressure: at most two scans
// per stream are held). A scan that fails gets a result with `failure`; the
// stream itself ends with a status only for cancellation, deadline, shutdown or
// a half-close in the middle of a scan.
class StreamReactor final : public grpc::ServerBidiReactor<v1::ScanChunk, v1::RegistrationResult> {
 public:
  StreamReactor(RegistrationServiceImpl& service, grpc::CallbackServerContext* context);
  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;
  // The server is shutting down: end the stream once the current scan is answered.
  void Drain();
  // A scan's upload broke a limit (UploadWatchdog): end the stream with `status`
  // once the scan before it is answered.
  void Expire(const grpc::Status& status);

 private:
  // A complete scan: a job for the pool, or (failure set) a result to send as is.
  struct ReadyScan {
    ScanJob job;
    grpc::Status problem;  // not OK: the scan failed before reaching a worker
    uint64_t points = 0;
  };
  ReadyScan TakeScan();
  void Dispatch(ReadyScan scan);
  void WriteResult(const grpc::Status& status, const ReadyScan& scan,
                   v1::RegistrationResult result);
  // Under mutex_: true (once) when nothing is pending and the stream is over;
  // then *status is what to finish with.
  bool ShouldFinishLocked(grpc::Status* status);
  // Frees the in-flight slot and ends the stream; called once (after
  // ShouldFinishLocked said so).
  void FinishStream(const grpc::Status& status);

  RegistrationServiceImpl& service_;
  grpc::CallbackServerContext* context_;
  bool admitted_ = false;
  std::string client_;  // the client's address, as Admit counted it
  std::shared_ptr<WatchedUpload> upload_;
  v1::ScanChunk chunk_;
  // Touched only by the read path (one read outstanding at a time).
  std::optional<ScanAssembler> assembler_;
  std::optional<grpc::Status> scan_problem_;  // the scan being read is bad: skip to its end
  std::chrono::steady_clock::time_point scan_started_;
  uint64_t next_index_ = 0;

  std::mutex mutex_;
  bool busy_ = false;  // a scan is on a worker or its result is being written
  std::optional<ReadyScan> waiting_;
  bool read_paused_ = false;
  bool reads_done_ = false;
  bool draining_ = false;
  bool finished_ = false;
  std::optional<grpc::Status> fatal_;        // ends the stream as soon as nothing is pending
  std::optional<grpc::Status> half_closed_;  // the client half-closed in the middle of a scan
  v1::RegistrationResult result_;            // the result being written
};

}  // namespace r3pm::server
