#include "server/scan_reactors.h"

#include "r3pm/v1/status_name.h"
#include "server/status_mapping.h"

namespace r3pm::server {

namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

v1::RegistrationResult FailureResult(const grpc::Status& status, const v1::ScanHeader& header,
                                     uint64_t scan_index) {
  v1::RegistrationResult result;
  result.set_request_id(header.request_id());
  result.set_cad_id(header.cad_id());
  result.set_scan_index(scan_index);
  v1::ScanFailure* failure = result.mutable_failure();
  failure->set_code(static_cast<int32_t>(status.error_code()));
  failure->set_code_name(v1::StatusCodeName(status.error_code()));
  failure->set_message(status.error_message());
  return result;
}

// Problems that belong to the stream, not to one scan: they end the stream.
bool EndsStream(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::CANCELLED ||
         status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
}

}  // namespace

// ---------------------------------------------------------------- Register, IdentifyPart

template <>
const char* SingleScanReactor<v1::RegistrationResult>::Method() {
  return "Register";
}

template <>
const char* SingleScanReactor<v1::IdentificationResult>::Method() {
  return "IdentifyPart";
}

template <typename Response>
SingleScanReactor<Response>::SingleScanReactor(RegistrationServiceImpl& service,
                                               grpc::CallbackServerContext* context,
                                               Response* response)
    : service_(service),
      context_(context),
      response_(response),
      assembler_(service.max_scan_points()) {
  job_.started = std::chrono::steady_clock::now();
  const grpc::Status admission = service_.Admit(*context_, Method(), &client_);
  if (!admission.ok()) {
    Complete(admission);
    return;
  }
  admitted_ = true;
  upload_ = service_.uploads().Watch([this](const grpc::Status& status) { Complete(status); });
  const auto guard = upload_->Guard();  // no expiry before the first read is posted
  upload_->Begin();
  StartRead(&chunk_);
}

template <typename Response>
void SingleScanReactor<Response>::OnReadDone(bool ok) {
  const auto guard = upload_->Guard();
  if (completed_) return;
  if (!ok) {  // the client half-closed: the scan is complete
    upload_->End();
    if (context_->IsCancelled()) {
      Complete({grpc::StatusCode::CANCELLED, "the client cancelled the upload"});
      return;
    }
    try {
      points_ = assembler_.points_received();
      job_.cloud = assembler_.TakeCloud();
    } catch (...) {
      Complete(StatusFromException(std::current_exception()));
      return;
    }
    job_.header = assembler_.header();
    job_.receive_ms = MsSince(job_.started);
    if (const grpc::Status slot = service_.Reserve(context_); !slot.ok()) {
      Complete(slot);
      return;
    }
    reserved_ = true;
    service_.pool().Submit([this](NetWorkspace& workspace) {
      Complete(service_.Process(job_, context_, workspace, response_));
    });
    return;
  }
  upload_->Touch();
  try {
    if (scan_ended_) {
      throw RequestError(grpc::StatusCode::INVALID_ARGUMENT,
                         std::string("a message followed the one marked end_of_scan: ") + Method() +
                             " takes one scan (RegisterStream takes several)");
    }
    scan_ended_ = assembler_.Add(chunk_);
    if (assembler_.messages() == 1) {
      service_.AssignRequestId(assembler_.mutable_header());
      service_.CheckHeader(assembler_.header(), response_);
    }
  } catch (...) {
    Complete(StatusFromException(std::current_exception()));
    return;
  }
  StartRead(&chunk_);
}

template <typename Response>
void SingleScanReactor<Response>::Complete(const grpc::Status& status) {
  if (completed_.exchange(true)) return;
  // The slot is free once the answer is decided, not when gRPC later reports the
  // call done: a client that sends its next request at once must find it free.
  if (reserved_) service_.Release();
  const uint64_t points = points_ > 0 ? points_ : assembler_.points_received();
  service_.Record(Method(), status, assembler_.header(), points, MsSince(job_.started),
                  status.ok() ? response_ : static_cast<Response*>(nullptr), context_->peer());
  Finish(status);
}

template <typename Response>
void SingleScanReactor<Response>::OnDone() {
  if (upload_) upload_->Detach();
  if (admitted_) service_.CloseUpload(client_);
  delete this;
}

template class SingleScanReactor<v1::RegistrationResult>;
template class SingleScanReactor<v1::IdentificationResult>;

// ---------------------------------------------------------------- RegisterStream

StreamReactor::StreamReactor(RegistrationServiceImpl& service, grpc::CallbackServerContext* context)
    : service_(service), context_(context) {
  const grpc::Status admission = service_.Admit(*context_, "RegisterStream", &client_);
  if (!admission.ok()) {
    service_.Record("RegisterStream", admission, v1::ScanHeader(), 0, 0.0,
                    static_cast<const v1::RegistrationResult*>(nullptr), context_->peer());
    finished_ = true;
    Finish(admission);
    return;
  }
  admitted_ = true;
  upload_ = service_.uploads().Watch([this](const grpc::Status& status) { Expire(status); });
  service_.AddStream(this);
  const auto guard = upload_->Guard();  // no expiry before the first read is posted
  if (service_.draining()) Drain();
  StartRead(&chunk_);
}

void StreamReactor::Expire(const grpc::Status& status) {
  grpc::Status final_status;
  bool finish = false;
  {
    std::lock_guard lock(mutex_);
    if (!fatal_) fatal_ = status;
    finish = ShouldFinishLocked(&final_status);
  }
  if (finish) FinishStream(final_status);
}

void StreamReactor::OnReadDone(bool ok) {
  const auto guard = upload_->Guard();
  if (!ok) {
    upload_->End();
    grpc::Status status;
    bool finish = false;
    {
      std::lock_guard lock(mutex_);
      reads_done_ = true;
      if (context_->IsCancelled()) {
        fatal_ = grpc::Status(grpc::StatusCode::CANCELLED, "the client cancelled the stream");
      } else if (assembler_) {
        half_closed_ = grpc::Status(
            grpc::StatusCode::INVALID_ARGUMENT,
            "the stream ended in the middle of scan " + std::to_string(next_index_) +
                " (its last message did not set end_of_scan); that scan was not registered");
      }
      finish = ShouldFinishLocked(&status);
    }
    if (finish) FinishStream(status);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    if (finished_ || fatal_) return;  // ending (e.g. the upload expired): read no more
  }
  if (!assembler_) {
    assembler_.emplace(service_.max_scan_points());
    scan_problem_.reset();
    scan_started_ = std::chrono::steady_clock::now();
    upload_->Begin();
  } else {
    upload_->Touch();
  }
  if (!scan_problem_) {
    try {
      assembler_->Add(chunk_);
      if (assembler_->messages() == 1) {
        service_.AssignRequestId(assembler_->mutable_header());
        service_.CheckHeader(assembler_->header());
      }
    } catch (...) {
      scan_problem_ = StatusFromException(std::current_exception());
    }
  }
  if (!chunk_.end_of_scan()) {
    StartRead(&chunk_);
    return;
  }

  upload_->End();  // between scans a production line's stream may stay quiet
  ReadyScan scan = TakeScan();
  bool dispatch = false, read_more = true, finish = false;
  grpc::Status status;
  {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    if (draining_) {
      // Arrived after shutdown began: not started, the client resends it elsewhere.
      read_more = false;
      finish = ShouldFinishLocked(&status);
    } else if (busy_) {
      waiting_ = std::move(scan);
      read_paused_ = true;
      read_more = false;
    } else {
      busy_ = true;
      dispatch = true;
    }
  }
  if (dispatch) Dispatch(std::move(scan));
  if (read_more) StartRead(&chunk_);
  if (finish) FinishStream(status);
}

StreamReactor::ReadyScan StreamReactor::TakeScan() {
  ReadyScan scan;
  scan.job.started = scan_started_;
  scan.job.scan_index = next_index_++;
  scan.points = assembler_->points_received();
  if (!scan_problem_) {
    try {
      scan.job.cloud = assembler_->TakeCloud();
    } catch (...) {
      scan_problem_ = StatusFromException(std::current_exception());
    }
  }
  scan.job.header = assembler_->header();
  scan.job.receive_ms = MsSince(scan_started_);
  if (scan_problem_) scan.problem = *scan_problem_;
  assembler_.reset();
  scan_problem_.reset();
  return scan;
}

void StreamReactor::Dispatch(ReadyScan scan) {
  if (!scan.problem.ok()) {
    WriteResult(scan.problem, scan,
                FailureResult(scan.problem, scan.job.header, scan.job.scan_index));
    return;
  }
  if (const grpc::Status slot = service_.Reserve(nullptr); !slot.ok()) {
    WriteResult(slot, scan, FailureResult(slot, scan.job.header, scan.job.scan_index));
    return;
  }
  auto shared = std::make_shared<ReadyScan>(std::move(scan));
  service_.pool().Submit([this, shared](NetWorkspace& workspace) {
    v1::RegistrationResult result;
    const grpc::Status status = service_.Process(shared->job, context_, workspace, &result);
    service_.Release();  // see RegisterReactor::Complete
    if (!status.ok()) result = FailureResult(status, shared->job.header, shared->job.scan_index);
    WriteResult(status, *shared, std::move(result));
  });
}

void StreamReactor::WriteResult(const grpc::Status& status, const ReadyScan& scan,
                                v1::RegistrationResult result) {
  service_.Record("RegisterStream", status, scan.job.header, scan.points, MsSince(scan.job.started),
                  &result, context_->peer());
  if (EndsStream(status)) {
    grpc::Status final_status;
    bool finish = false;
    {
      std::lock_guard lock(mutex_);
      busy_ = false;
      waiting_.reset();
      fatal_ = status;
      finish = ShouldFinishLocked(&final_status);
    }
    if (finish) FinishStream(final_status);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    result_ = std::move(result);
  }
  StartWrite(&result_);
}

void StreamReactor::OnWriteDone(bool ok) {
  std::optional<ReadyScan> next;
  bool resume = false, finish = false;
  grpc::Status status;
  {
    std::lock_guard lock(mutex_);
    busy_ = false;
    if (!ok) {
      waiting_.reset();
      if (!fatal_) fatal_ = grpc::Status(grpc::StatusCode::CANCELLED, "the client went away");
    } else if (waiting_) {
      next = std::move(waiting_);
      waiting_.reset();
      busy_ = true;
      resume = read_paused_ && !reads_done_ && !draining_;
      read_paused_ = false;
    }
    finish = ShouldFinishLocked(&status);
  }
  if (next) Dispatch(std::move(*next));
  if (resume) StartRead(&chunk_);
  if (finish) FinishStream(status);
}

void StreamReactor::Drain() {
  grpc::Status status;
  bool finish = false;
  {
    std::lock_guard lock(mutex_);
    draining_ = true;
    finish = ShouldFinishLocked(&status);
  }
  if (finish) FinishStream(status);
}

bool StreamReactor::ShouldFinishLocked(grpc::Status* status) {
  if (finished_ || busy_ || waiting_) return false;
  if (fatal_) {
    *status = *fatal_;
  } else if (reads_done_) {
    *status = half_closed_ ? *half_closed_ : grpc::Status::OK;
  } else if (draining_) {
    *status = grpc::Status(grpc::StatusCode::UNAVAILABLE,
                           "the server is shutting down; open a new stream to another replica");
  } else {
    return false;
  }
  finished_ = true;
  return true;
}

void StreamReactor::FinishStream(const grpc::Status& status) {
  Finish(status);
}

void StreamReactor::OnDone() {
  if (upload_) upload_->Detach();
  if (admitted_) {
    service_.RemoveStream(this);
    service_.CloseUpload(client_);
  }
  delete this;
}

}  // namespace r3pm::server
