#include "r3pm/common/error.h"
#include "r3pm/net/matching.h"

namespace r3pm {

void EstimateCorrespondences(const Eigen::Ref<const Eigen::MatrixXf>& assignment, const Points& cad,
                             Correspondences& out) {
  if (assignment.cols() != cad.cols())
    throw Error(ErrorCode::kInvalidArgument,
                "correspondences: assignment has " + std::to_string(assignment.cols()) +
                    " columns but the CAD cloud " + std::to_string(cad.cols()) + " points");
  out.weights = assignment.rowwise().sum();
  // Eq. (estimate corr): y_hat = Y M^T, each column divided by its row mass.
  out.targets.resize(3, assignment.rows());
  out.targets.noalias() = cad * assignment.transpose();
  out.targets.array().rowwise() /= (out.weights.array() + kMatchEpsilon).transpose();
}

Correspondences EstimateCorrespondences(const Eigen::MatrixXf& assignment, const Points& cad) {
  Correspondences out;
  EstimateCorrespondences(assignment, cad, out);
  return out;
}

}  // namespace r3pm
