#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/net/matching.h"

namespace r3pm {
namespace {

void CheckChannels(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                   const Eigen::Ref<const Eigen::MatrixXf>& cad_features, Eigen::Index fixed_rows,
                   const char* what) {
  if (source_features.rows() != cad_features.rows())
    throw Error(ErrorCode::kInvalidArgument, std::string(what) + ": source features have " +
                                                 std::to_string(source_features.rows()) +
                                                 " channels, CAD features " +
                                                 std::to_string(cad_features.rows()));
  if (fixed_rows < 0 || fixed_rows > source_features.rows())
    throw Error(ErrorCode::kInvalidArgument, std::string(what) + ": " + std::to_string(fixed_rows) +
                                                 " fixed channels of " +
                                                 std::to_string(source_features.rows()));
}

void CheckShape(const Eigen::Ref<const Eigen::MatrixXf>& matrix, Eigen::Index rows,
                Eigen::Index cols, const char* what) {
  if (matrix.rows() != rows || matrix.cols() != cols)
    throw Error(ErrorCode::kInvalidArgument,
                std::string("feature affinity: the ") + what + " is " +
                    std::to_string(matrix.rows()) + " x " + std::to_string(matrix.cols()) +
                    ", expected " + std::to_string(rows) + " x " + std::to_string(cols));
}

double GemmFlops(Eigen::Index channels, Eigen::Index rows, Eigen::Index cols) {
  return 2.0 * static_cast<double>(channels * rows * cols);
}

}  // namespace

void FixedChannelProduct(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                         const Eigen::Ref<const Eigen::MatrixXf>& cad_features, Eigen::Index rows,
                         Eigen::Ref<Eigen::MatrixXf> product, int threads) {
  CheckChannels(source_features, cad_features, rows, "fixed-channel product");
  CheckShape(product, source_features.cols(), cad_features.cols(), "fixed-channel product");
  const auto source = source_features.bottomRows(rows);
  const auto cad = cad_features.bottomRows(rows);
  ParallelFor(cad.cols(), ThreadsFor(GemmFlops(rows, source.cols(), cad.cols()), threads),
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                product.middleCols(begin, end - begin).noalias() =
                    source.transpose() * cad.middleCols(begin, end - begin);
              });
}

void FeatureAffinity(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                     const Eigen::Ref<const Eigen::MatrixXf>& cad_features, MatchParameters params,
                     Eigen::Index fixed_rows,
                     const Eigen::Ref<const Eigen::MatrixXf>& fixed_product,
                     Eigen::Ref<Eigen::MatrixXf> log_affinity, int threads) {
  CheckChannels(source_features, cad_features, fixed_rows, "feature affinity");
  const Eigen::Index rows = source_features.cols(), cols = cad_features.cols();
  CheckShape(log_affinity, rows, cols, "log affinity");
  if (fixed_rows > 0) CheckShape(fixed_product, rows, cols, "fixed-channel product");
  const float beta = params.beta;
  // log m_jk = 2 beta F_xj.F_yk - beta (||F_xj||^2 - alpha) - beta ||F_yk||^2
  const Eigen::ArrayXf row_term =
      beta * (source_features.colwise().squaredNorm().transpose().array() - params.alpha);
  const Eigen::ArrayXf column_term =
      beta * cad_features.colwise().squaredNorm().transpose().array();
  const Eigen::Index moving = source_features.rows() - fixed_rows;
  const auto source = source_features.topRows(moving);
  const auto cad = cad_features.topRows(moving);
  ParallelFor(
      cols, ThreadsFor(GemmFlops(moving, rows, cols), threads),
      [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        auto block = log_affinity.middleCols(begin, end - begin);
        block.noalias() = (2.0f * beta) * source.transpose() * cad.middleCols(begin, end - begin);
        for (std::ptrdiff_t k = begin; k < end; ++k) {
          auto column = log_affinity.col(k).array();
          if (fixed_rows > 0)
            column += (2.0f * beta) * fixed_product.col(k).array() - row_term - column_term(k);
          else
            column -= row_term + column_term(k);
        }
      });
}

void FeatureAffinity(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                     const Eigen::Ref<const Eigen::MatrixXf>& cad_features, MatchParameters params,
                     Eigen::Ref<Eigen::MatrixXf> log_affinity, int threads) {
  FeatureAffinity(source_features, cad_features, params, 0, Eigen::MatrixXf(), log_affinity,
                  threads);
}

Eigen::MatrixXf FeatureAffinity(const Eigen::MatrixXf& source_features,
                                const Eigen::MatrixXf& cad_features, MatchParameters params,
                                int threads) {
  Eigen::MatrixXf log_affinity(source_features.cols(), cad_features.cols());
  FeatureAffinity(source_features, cad_features, params, log_affinity, threads);
  return log_affinity;
}

}  // namespace r3pm
