#pragma once
// Private to r3pm_net: one set of threads for a whole multi-step computation.
// A thread start costs tens of microseconds; a coarse iteration has ~25 steps
// (layers, Sinkhorn half-steps), so starting threads per step would cost more
// than the steps. Workers meet at a std::barrier between steps instead.

#include <Eigen/Core>
#include <barrier>
#include <utility>

#include "r3pm/common/parallel.h"

namespace r3pm {

using WorkerBarrier = std::barrier<>;

// Runs body(worker, barrier) on `workers` threads; the caller is worker 0. A
// worker that throws drops out of the barrier so the others cannot deadlock;
// the exception is rethrown after all have finished.
template <typename Body>
void ParallelRegion(int workers, Body&& body) {
  WorkerBarrier sync(workers);
  ParallelFor(workers, workers, [&](std::ptrdiff_t worker, std::ptrdiff_t) {
    try {
      body(static_cast<int>(worker), sync);
    } catch (...) {
      sync.arrive_and_drop();
      throw;
    }
  });
}

// Worker w's share [begin, end) of n items, contiguous and in order.
inline std::pair<Eigen::Index, Eigen::Index> WorkerShare(Eigen::Index n, int worker, int workers) {
  return {n * worker / workers, n * (worker + 1) / workers};
}

// Layer buffers shared by workers: worker w's points start at float pitch * begin,
// pitch being the widest layer, and are stored contiguously (channels x points)
// from there; so blocks never overlap whatever the layer's width, and each
// worker's activations stay dense in cache.

}  // namespace r3pm
