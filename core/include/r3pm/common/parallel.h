#pragma once
// Explicit per-call parallelism: a caller passes how many threads it may use;
// nothing process-wide is changed (no OpenMP, no Eigen::setNbThreads).

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace r3pm {

// Runs body(begin, end) over [0, n) split into at most `threads` contiguous
// chunks; the calling thread takes the first chunk. Exceptions propagate.
template <typename Body>
void ParallelFor(std::ptrdiff_t n, int threads, Body&& body) {
  const std::ptrdiff_t chunks =
      std::clamp<std::ptrdiff_t>(threads, 1, std::max<std::ptrdiff_t>(n, 1));
  if (chunks == 1) {
    body(std::ptrdiff_t{0}, n);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<size_t>(chunks));
  std::vector<std::thread> workers;
  workers.reserve(static_cast<size_t>(chunks - 1));
  auto run = [&](std::ptrdiff_t c) {
    try {
      body(n * c / chunks, n * (c + 1) / chunks);
    } catch (...) {
      errors[static_cast<size_t>(c)] = std::current_exception();
    }
  };
  for (std::ptrdiff_t c = 1; c < chunks; ++c) workers.emplace_back(run, c);
  run(0);
  for (auto& w : workers) w.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace r3pm
