#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "parallel_region.h"
#include "r3pm/common/error.h"
#include "r3pm/net/layers.h"
#include "r3pm/net/matching.h"

namespace r3pm {
namespace {

// The iteration runs on scalings instead of log potentials. With the row
// shift r_j = max(0, max_k L_jk) (the slack's 0 included) and
// K_jk = exp(L_jk - r_j) <= 1, the log-domain potentials a_j, b_k of the
// padded formulation are carried as
//   w_j = exp(r_j - a_j) = 1 / (exp(-r_j) + sum_k K_jk v_k)   (row step)
//   v_k = exp(-b_k)      = 1 / (1       + sum_j K_jk w_j)   (column step)
// and M_jk = K_jk w_j v_k. Every factor stays in [1 / (J + 1), 1] or is the
// kernel itself, so nothing overflows; an entry of K that underflows was more
// than 87 below its row's largest term, which the log domain adds as a
// rounding error too. One exp per entry instead of two per iteration.

// Rows [begin, end): r_j, then K in place of L.
void KernelRows(Eigen::Ref<Eigen::MatrixXf> matrix, Eigen::Index begin, Eigen::Index end,
                Eigen::ArrayXf& shift, Eigen::ArrayXf& slack) {
  const Eigen::Index len = end - begin, cols = matrix.cols();
  auto r = shift.segment(begin, len);
  r.setZero();  // the slack entry's 0
  for (Eigen::Index k = 0; k < cols; ++k) r = r.max(matrix.col(k).segment(begin, len).array());
  for (Eigen::Index k = 0; k < cols; ++k) {
    auto block = matrix.col(k).segment(begin, len).array();
    block = (block - r).exp();
  }
  slack.segment(begin, len) = (-r).exp();
}

// Rows [begin, end): w_j = 1 / (exp(-r_j) + sum_k K_jk v_k), summed over k in order.
void ScaleRows(const Eigen::Ref<Eigen::MatrixXf>& kernel, const Eigen::ArrayXf& col_scale,
               const Eigen::ArrayXf& slack, Eigen::Index begin, Eigen::Index end,
               Eigen::ArrayXf& sum, Eigen::ArrayXf& row_scale) {
  const Eigen::Index len = end - begin, cols = kernel.cols();
  sum.head(len).setZero();
  for (Eigen::Index k = 0; k < cols; ++k)
    sum.head(len) += kernel.col(k).segment(begin, len).array() * col_scale(k);
  row_scale.segment(begin, len) = (slack.segment(begin, len) + sum.head(len)).inverse();
}

// Columns [begin, end): v_k = 1 / (1 + sum_j K_jk w_j).
void ScaleColumns(const Eigen::Ref<Eigen::MatrixXf>& kernel, const Eigen::ArrayXf& row_scale,
                  Eigen::Index begin, Eigen::Index end, Eigen::ArrayXf& col_scale) {
  for (Eigen::Index k = begin; k < end; ++k)
    col_scale(k) = 1.0f / (1.0f + kernel.col(k).dot(row_scale.matrix()));
}

}  // namespace

void SinkhornInPlace(Eigen::Ref<Eigen::MatrixXf> log_affinity, int iterations, int threads) {
  if (iterations < 1)
    throw Error(ErrorCode::kInvalidArgument,
                "Sinkhorn: iterations must be at least 1, got " + std::to_string(iterations));
  const Eigen::Index rows = log_affinity.rows(), cols = log_affinity.cols();
  if (rows == 0 || cols == 0) return;
  const int workers = static_cast<int>(std::min<Eigen::Index>(
      ThreadsFor(4.0 * static_cast<double>(rows * cols) * (iterations + 5), threads),
      std::min(rows, cols)));
  Eigen::ArrayXf shift(rows), slack(rows), row_scale(rows);
  Eigen::ArrayXf col_scale = Eigen::ArrayXf::Ones(cols);
  // One set of workers for all iterations: rows split for the row step,
  // columns for the column step, a barrier between the two.
  ParallelRegion(workers, [&](int worker, WorkerBarrier& sync) {
    const auto [row_begin, row_end] = WorkerShare(rows, worker, workers);
    const auto [col_begin, col_end] = WorkerShare(cols, worker, workers);
    Eigen::ArrayXf sum(row_end - row_begin);
    KernelRows(log_affinity, row_begin, row_end, shift, slack);
    for (int it = 0; it < iterations; ++it) {
      ScaleRows(log_affinity, col_scale, slack, row_begin, row_end, sum, row_scale);
      sync.arrive_and_wait();
      ScaleColumns(log_affinity, row_scale, col_begin, col_end, col_scale);
      sync.arrive_and_wait();
    }
    // Assignments below float's normal range are flushed to 0: denormals would
    // slow every later product with M (the correspondence GEMM) many times over.
    constexpr float kSmallestNormal = std::numeric_limits<float>::min();
    for (Eigen::Index k = col_begin; k < col_end; ++k) {
      auto m = log_affinity.col(k).array();
      m = m * row_scale * col_scale(k);
      m = (m < kSmallestNormal).select(0.0f, m);
    }
  });
}

Eigen::MatrixXf Sinkhorn(const Eigen::MatrixXf& log_affinity, int iterations, int threads) {
  Eigen::MatrixXf assignment = log_affinity;
  SinkhornInPlace(assignment, iterations, threads);
  return assignment;
}

}  // namespace r3pm
