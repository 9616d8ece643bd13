#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/net/matching.h"

namespace r3pm {

void FeatureAffinity(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                     const Eigen::Ref<const Eigen::MatrixXf>& cad_features, MatchParameters params,
                     Eigen::Ref<Eigen::MatrixXf> log_affinity, int threads) {
  if (source_features.rows() != cad_features.rows())
    throw Error(ErrorCode::kInvalidArgument,
                "feature affinity: source features have " + std::to_string(source_features.rows()) +
                    " channels, CAD features " + std::to_string(cad_features.rows()));
  const float beta = params.beta;
  // log m_jk = 2 beta F_xj.F_yk - beta (||F_xj||^2 - alpha) - beta ||F_yk||^2
  const Eigen::ArrayXf row_term =
      beta * (source_features.colwise().squaredNorm().transpose().array() - params.alpha);
  const Eigen::ArrayXf column_term =
      beta * cad_features.colwise().squaredNorm().transpose().array();
  const double flops = 2.0 * static_cast<double>(source_features.rows() * source_features.cols() *
                                                 cad_features.cols());
  ParallelFor(cad_features.cols(), ThreadsFor(flops, threads),
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                auto block = log_affinity.middleCols(begin, end - begin);
                block.noalias() = (2.0f * beta) * source_features.transpose() *
                                  cad_features.middleCols(begin, end - begin);
                for (std::ptrdiff_t k = begin; k < end; ++k)
                  log_affinity.col(k).array() -= row_term + column_term(k);
              });
}

Eigen::MatrixXf FeatureAffinity(const Eigen::MatrixXf& source_features,
                                const Eigen::MatrixXf& cad_features, MatchParameters params,
                                int threads) {
  Eigen::MatrixXf log_affinity(source_features.cols(), cad_features.cols());
  FeatureAffinity(source_features, cad_features, params, log_affinity, threads);
  return log_affinity;
}

}  // namespace r3pm
