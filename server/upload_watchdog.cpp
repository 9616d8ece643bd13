#include "server/upload_watchdog.h"

#include <algorithm>
#include <string>

namespace r3pm::server {

namespace {

std::string Seconds(std::chrono::milliseconds ms) {
  const double s = static_cast<double>(ms.count()) / 1e3;
  std::string text = std::to_string(s);
  text.erase(text.find_last_not_of('0') + 1);
  if (text.back() == '.') text.pop_back();
  return text + " s";
}

}  // namespace

void WatchedUpload::Begin() {
  active_ = true;
  started_ = last_message_ = std::chrono::steady_clock::now();
}

void WatchedUpload::Touch() {
  last_message_ = std::chrono::steady_clock::now();
}

void WatchedUpload::End() {
  active_ = false;
}

void WatchedUpload::Detach() {
  const std::lock_guard lock(mutex_);
  expire_ = nullptr;
}

bool WatchedUpload::CheckLocked(std::chrono::steady_clock::time_point now,
                                const UploadLimits& limits) {
  if (!expire_) return true;
  if (!active_) return false;
  std::string broken;
  if (now - last_message_ > limits.idle_timeout) {
    broken = "the upload sent nothing for " + Seconds(limits.idle_timeout) +
             " (the server's upload idle timeout, --upload-idle-timeout)";
  } else if (now - started_ > limits.time_limit) {
    broken = "the scan was still arriving after " + Seconds(limits.time_limit) +
             " (the server's upload time limit, --upload-time-limit)";
  } else {
    return false;
  }
  Expire expire = std::move(expire_);
  expire_ = nullptr;
  active_ = false;
  expire(grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                      broken + "; send each scan in one go, without pauses"));
  return true;
}

UploadWatchdog::UploadWatchdog(UploadLimits limits) : limits_(limits), thread_([this] { Run(); }) {}

UploadWatchdog::~UploadWatchdog() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  stop_.notify_all();
  thread_.join();
}

std::shared_ptr<WatchedUpload> UploadWatchdog::Watch(WatchedUpload::Expire expire) {
  auto upload = std::make_shared<WatchedUpload>(std::move(expire));
  const std::lock_guard lock(mutex_);
  uploads_.push_back(upload);
  return upload;
}

void UploadWatchdog::Run() {
  // A tenth of the shorter limit, so an upload ends at most 10 % past it.
  const auto period = std::clamp(std::min(limits_.idle_timeout, limits_.time_limit) / 10,
                                 std::chrono::milliseconds(10), std::chrono::milliseconds(500));
  std::unique_lock lock(mutex_);
  while (!stop_.wait_for(lock, period, [this] { return stopping_; })) {
    std::vector<std::shared_ptr<WatchedUpload>> uploads = uploads_;
    lock.unlock();  // an expiry finishes a call: never under the list's lock
    const auto now = std::chrono::steady_clock::now();
    std::vector<const WatchedUpload*> over;
    for (const auto& upload : uploads) {
      const std::lock_guard guard(upload->mutex_);
      if (upload->CheckLocked(now, limits_)) over.push_back(upload.get());
    }
    lock.lock();
    std::erase_if(uploads_, [&](const std::shared_ptr<WatchedUpload>& upload) {
      return std::find(over.begin(), over.end(), upload.get()) != over.end();
    });
  }
}

}  // namespace r3pm::server
