#pragma once
// A fixed set of pipeline threads (by default one per core) and a FIFO of jobs.
// Each worker owns a NetWorkspace, so the N x M matrices of the network are
// allocated once per worker instead of once per request. The queue itself is not
// bounded here: the service's in-flight limit bounds what can wait in it.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "r3pm/net/r3pm_net.h"

namespace r3pm::server {

class WorkerPool {
 public:
  using Job = std::function<void(NetWorkspace& workspace)>;

  explicit WorkerPool(int workers);
  ~WorkerPool();  // runs the jobs still queued, then joins
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Jobs must not throw; they report their own failures.
  void Submit(Job job);
  int size() const { return static_cast<int>(threads_.size()); }

 private:
  void Run();

  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Job> jobs_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace r3pm::server
