#pragma once
// Soft correspondences (paper Sec. 3.2-3.4): feature affinity, Sinkhorn with
// slack, and the matched target points. Matrices are J x K: source rows, CAD columns.

#include <Eigen/Core>

#include "r3pm/common/types.h"
#include "r3pm/net/param_net.h"

namespace r3pm {

// Eq. (soft_matching) in the log domain:
//   log m_jk = -beta * (||F_xj - F_yk||^2 - alpha)
// with ||a - b||^2 = ||a||^2 + ||b||^2 - 2 a.b, so the cost is one GEMM F_x^T F_y.
// Features are D x J and D x K; `log_affinity` must be J x K.
void FeatureAffinity(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                     const Eigen::Ref<const Eigen::MatrixXf>& cad_features, MatchParameters params,
                     Eigen::Ref<Eigen::MatrixXf> log_affinity, int threads);
Eigen::MatrixXf FeatureAffinity(const Eigen::MatrixXf& source_features,
                                const Eigen::MatrixXf& cad_features, MatchParameters params,
                                int threads = 1);

// F_x^T F_y over the bottom `rows` channels of both: channels that do not move
// with the pose (the local context, 2/3 of the shipped model's D). Computed once
// per registration, it leaves each coarse iteration's GEMM the other channels.
// `product` must be J x K; 0 <= rows <= D.
void FixedChannelProduct(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                         const Eigen::Ref<const Eigen::MatrixXf>& cad_features, Eigen::Index rows,
                         Eigen::Ref<Eigen::MatrixXf> product, int threads);
// FeatureAffinity with the bottom `fixed_rows` channels' product given
// (FixedChannelProduct of the same features in those channels).
void FeatureAffinity(const Eigen::Ref<const Eigen::MatrixXf>& source_features,
                     const Eigen::Ref<const Eigen::MatrixXf>& cad_features, MatchParameters params,
                     Eigen::Index fixed_rows,
                     const Eigen::Ref<const Eigen::MatrixXf>& fixed_product,
                     Eigen::Ref<Eigen::MatrixXf> log_affinity, int threads);

// Sinkhorn normalization with a slack row and column, as RPMNet's log-domain
// sinkhorn(): the J x K matrix is padded with a zero row and column; each
// iteration normalizes every non-slack row over all K+1 columns, then every
// non-slack column over all J+1 rows. The slack entries let a point stay
// unmatched, so rows and columns of the returned block sum to at most 1.
// Computed on row and column scalings of a row-shifted kernel (one exp per
// entry), which equals the log-domain sequence to float rounding.
// In place: `log_affinity` (J x K) in, the assignment M out. iterations >= 1.
void SinkhornInPlace(Eigen::Ref<Eigen::MatrixXf> log_affinity_to_assignment, int iterations,
                     int threads);
Eigen::MatrixXf Sinkhorn(const Eigen::MatrixXf& log_affinity, int iterations, int threads = 1);

// Eq. (estimate corr): y_hat_j = sum_k m_jk y_k / (sum_k m_jk + 1e-5) and the
// match weight of each source point w_j = sum_k m_jk (RPMNet's weights for Kabsch).
struct Correspondences {
  Points targets;           // 3 x J
  Eigen::VectorXf weights;  // J
};
void EstimateCorrespondences(const Eigen::Ref<const Eigen::MatrixXf>& assignment, const Points& cad,
                             Correspondences& out);
Correspondences EstimateCorrespondences(const Eigen::MatrixXf& assignment, const Points& cad);

inline constexpr float kMatchEpsilon = 1e-5f;  // RPMNet's _EPS

}  // namespace r3pm
