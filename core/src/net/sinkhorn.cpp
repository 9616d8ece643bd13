#include <algorithm>
#include <cmath>

#include "parallel_region.h"
#include "r3pm/net/layers.h"
#include "r3pm/net/matching.h"

namespace r3pm {
namespace {

// Rows j in [begin, end): a_j = logsumexp_k(L_jk - b_k, slack 0). The slack
// column's entry is 0 and is never itself column-normalized (its b is 0).
void NormalizeRows(const Eigen::Ref<Eigen::MatrixXf>& log_affinity, const Eigen::ArrayXf& col_pot,
                   Eigen::Index begin, Eigen::Index end, Eigen::ArrayXf& peak, Eigen::ArrayXf& sum,
                   Eigen::ArrayXf& row_pot) {
  const Eigen::Index len = end - begin, cols = log_affinity.cols();
  peak.head(len).setZero();  // the slack entry's 0
  for (Eigen::Index k = 0; k < cols; ++k)
    peak.head(len) =
        peak.head(len).max(log_affinity.col(k).segment(begin, len).array() - col_pot(k));
  sum.head(len) = (-peak.head(len)).exp();
  for (Eigen::Index k = 0; k < cols; ++k)
    sum.head(len) +=
        (log_affinity.col(k).segment(begin, len).array() - col_pot(k) - peak.head(len)).exp();
  row_pot.segment(begin, len) = peak.head(len) + sum.head(len).log();
}

// Columns k in [begin, end): b_k = logsumexp_j(L_jk - a_j, slack 0).
void NormalizeColumns(const Eigen::Ref<Eigen::MatrixXf>& log_affinity,
                      const Eigen::ArrayXf& row_pot, Eigen::Index begin, Eigen::Index end,
                      Eigen::ArrayXf& col_pot) {
  for (Eigen::Index k = begin; k < end; ++k) {
    const auto value = log_affinity.col(k).array() - row_pot;
    const float peak = std::max(value.maxCoeff(), 0.0f);
    col_pot(k) = peak + std::log(std::exp(-peak) + (value - peak).exp().sum());
  }
}

}  // namespace

void SinkhornLogDomainInPlace(Eigen::Ref<Eigen::MatrixXf> log_affinity, int iterations,
                              int threads) {
  const Eigen::Index rows = log_affinity.rows(), cols = log_affinity.cols();
  if (rows == 0 || cols == 0) return;
  const int workers = static_cast<int>(std::min<Eigen::Index>(
      ThreadsFor(20.0 * static_cast<double>(rows * cols), threads), std::min(rows, cols)));
  Eigen::ArrayXf row_pot = Eigen::ArrayXf::Zero(rows), col_pot = Eigen::ArrayXf::Zero(cols);
  // One set of workers for all iterations: rows split for the row step,
  // columns for the column step, a barrier between the two.
  ParallelRegion(workers, [&](int worker, WorkerBarrier& sync) {
    const auto [row_begin, row_end] = WorkerShare(rows, worker, workers);
    const auto [col_begin, col_end] = WorkerShare(cols, worker, workers);
    Eigen::ArrayXf peak(row_end - row_begin), sum(row_end - row_begin);
    for (int it = 0; it < iterations; ++it) {
      NormalizeRows(log_affinity, col_pot, row_begin, row_end, peak, sum, row_pot);
      sync.arrive_and_wait();
      NormalizeColumns(log_affinity, row_pot, col_begin, col_end, col_pot);
      sync.arrive_and_wait();
    }
    // Assignments below float's normal range are flushed to 0: denormals would
    // slow every later product with M (the correspondence GEMM) many times over.
    constexpr float kSmallestNormalLog = -87.0f;
    for (Eigen::Index k = col_begin; k < col_end; ++k) {
      auto log_m = log_affinity.col(k).array() - row_pot - col_pot(k);
      log_affinity.col(k).array() = (log_m < kSmallestNormalLog).select(0.0f, log_m.exp());
    }
  });
}

Eigen::MatrixXf SinkhornLogDomain(const Eigen::MatrixXf& log_affinity, int iterations,
                                  int threads) {
  Eigen::MatrixXf assignment = log_affinity;
  SinkhornLogDomainInPlace(assignment, iterations, threads);
  return assignment;
}

}  // namespace r3pm
