#include "r3pm/net/context_hypotheses.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/net/kabsch.h"

namespace r3pm {
namespace {

struct Correspondence {
  Eigen::Index source = 0, cad = 0;
};

void CheckInputs(const Points& points, const Eigen::MatrixXf& descriptors, const char* what) {
  const std::string side(what);
  if (points.cols() < 3)
    throw Error(ErrorCode::kInvalidArgument, "context hypotheses: the " + side + " cloud has " +
                                                 std::to_string(points.cols()) +
                                                 " points; at least 3 are needed");
  if (descriptors.cols() != points.cols() || descriptors.rows() == 0)
    throw Error(ErrorCode::kInvalidArgument, "context hypotheses: the " + side +
                                                 " descriptors are " +
                                                 std::to_string(descriptors.rows()) + " x " +
                                                 std::to_string(descriptors.cols()) + " for " +
                                                 std::to_string(points.cols()) + " points");
  if (!points.allFinite() || !descriptors.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "context hypotheses: the " + side + " input is not finite");
}

void CheckOptions(const ContextHypothesisOptions& o) {
  const auto positive = [](float v) { return std::isfinite(v) && v > 0; };
  if (o.iterations < 1 || o.iterations > 1'000'000)
    throw Error(ErrorCode::kInvalidArgument,
                "context hypotheses: iterations must be in 1..1000000, got " +
                    std::to_string(o.iterations));
  if (o.max_hypotheses < 1 || o.max_hypotheses > 100)
    throw Error(ErrorCode::kInvalidArgument,
                "context hypotheses: max_hypotheses must be in 1..100, got " +
                    std::to_string(o.max_hypotheses));
  if (!positive(o.inlier_distance) || !positive(o.min_edge) || !positive(o.distinct_rotation_deg))
    throw Error(ErrorCode::kInvalidArgument,
                "context hypotheses: inlier_distance, min_edge and distinct_rotation_deg must be "
                "positive and finite");
  if (!(o.edge_similarity > 0 && o.edge_similarity <= 1))
    throw Error(ErrorCode::kInvalidArgument,
                "context hypotheses: edge_similarity must be in (0, 1], got " +
                    std::to_string(o.edge_similarity));
}

Eigen::MatrixXf UnitColumns(const Eigen::MatrixXf& d) {
  Eigen::MatrixXf out = d;
  for (Eigen::Index j = 0; j < out.cols(); ++j) {
    const float norm = out.col(j).norm();
    if (norm > 0) out.col(j) /= norm;
  }
  return out;
}

// Each point's nearest descriptor on the other side, both ways; a mutual pair once.
std::vector<Correspondence> Correspondences(const Eigen::MatrixXf& source_d,
                                            const Eigen::MatrixXf& cad_d) {
  const Eigen::MatrixXf similarity =
      UnitColumns(source_d).transpose() * UnitColumns(cad_d);  // N x M cosines
  std::vector<Correspondence> out;
  std::vector<Eigen::Index> best_cad(static_cast<size_t>(similarity.rows()));
  for (Eigen::Index i = 0; i < similarity.rows(); ++i) {
    similarity.row(i).maxCoeff(&best_cad[static_cast<size_t>(i)]);
    out.push_back({i, best_cad[static_cast<size_t>(i)]});
  }
  for (Eigen::Index j = 0; j < similarity.cols(); ++j) {
    Eigen::Index i = 0;
    similarity.col(j).maxCoeff(&i);
    if (best_cad[static_cast<size_t>(i)] != j) out.push_back({i, j});
  }
  return out;
}

Eigen::Matrix4f Fit(const Points& gathered_source, const Points& gathered_cad,
                    const std::vector<size_t>& chosen) {
  Points s(3, static_cast<Eigen::Index>(chosen.size())), t(3, s.cols());
  for (size_t k = 0; k < chosen.size(); ++k) {
    s.col(static_cast<Eigen::Index>(k)) = gathered_source.col(static_cast<Eigen::Index>(chosen[k]));
    t.col(static_cast<Eigen::Index>(k)) = gathered_cad.col(static_cast<Eigen::Index>(chosen[k]));
  }
  return WeightedKabsch(s, t, Eigen::VectorXf::Ones(s.cols()));
}

// The correspondences as two 3 x C matrices, so that scoring a pose is one pass.
struct Gathered {
  Points source, cad;
};

Gathered Gather(const Points& source, const Points& cad, const std::vector<Correspondence>& c) {
  Gathered g{Points(3, static_cast<Eigen::Index>(c.size())),
             Points(3, static_cast<Eigen::Index>(c.size()))};
  for (size_t k = 0; k < c.size(); ++k) {
    g.source.col(static_cast<Eigen::Index>(k)) = source.col(c[k].source);
    g.cad.col(static_cast<Eigen::Index>(k)) = cad.col(c[k].cad);
  }
  return g;
}

// Squared residual of each correspondence under `transform`.
Eigen::VectorXf SquaredResiduals(const Gathered& g, const Eigen::Matrix4f& transform) {
  const Points moved =
      (transform.topLeftCorner<3, 3>() * g.source).colwise() + transform.topRightCorner<3, 1>();
  return (moved - g.cad).colwise().squaredNorm().transpose();
}

int CountInliers(const Gathered& g, const Eigen::Matrix4f& transform, float distance) {
  return static_cast<int>((SquaredResiduals(g, transform).array() < distance * distance).count());
}

std::vector<size_t> Inliers(const Gathered& g, const Eigen::Matrix4f& transform, float distance) {
  const Eigen::VectorXf d2 = SquaredResiduals(g, transform);
  std::vector<size_t> inliers;
  for (Eigen::Index k = 0; k < d2.size(); ++k)
    if (d2(k) < distance * distance) inliers.push_back(static_cast<size_t>(k));
  return inliers;
}

}  // namespace

std::vector<PoseHypothesis> ContextHypotheses(const Points& source,
                                              const Eigen::MatrixXf& source_descriptors,
                                              const Points& cad,
                                              const Eigen::MatrixXf& cad_descriptors,
                                              const ContextHypothesisOptions& options) {
  CheckInputs(source, source_descriptors, "source");
  CheckInputs(cad, cad_descriptors, "CAD");
  if (source_descriptors.rows() != cad_descriptors.rows())
    throw Error(ErrorCode::kInvalidArgument, "context hypotheses: source descriptors have " +
                                                 std::to_string(source_descriptors.rows()) +
                                                 " rows, CAD ones " +
                                                 std::to_string(cad_descriptors.rows()));
  CheckOptions(options);
  const std::vector<Correspondence> c = Correspondences(source_descriptors, cad_descriptors);
  const Gathered g = Gather(source, cad, c);
  const float min_edge2 = options.min_edge * options.min_edge;
  const float s2 = options.edge_similarity * options.edge_similarity;

  std::vector<PoseHypothesis> found;
  Rng rng(options.seed);
  const auto last = static_cast<int64_t>(c.size()) - 1;
  for (int it = 0; it < options.iterations; ++it) {
    const std::vector<size_t> sample = {static_cast<size_t>(rng.UniformInt(0, last)),
                                        static_cast<size_t>(rng.UniformInt(0, last)),
                                        static_cast<size_t>(rng.UniformInt(0, last))};
    // Pre-rejection: a rigid motion keeps every edge of the triangle.
    bool keep = true;
    for (int e = 0; e < 3 && keep; ++e) {
      const auto a = static_cast<Eigen::Index>(sample[static_cast<size_t>(e)]);
      const auto b = static_cast<Eigen::Index>(sample[static_cast<size_t>((e + 1) % 3)]);
      const float ls = (g.source.col(a) - g.source.col(b)).squaredNorm();
      const float lc = (g.cad.col(a) - g.cad.col(b)).squaredNorm();
      keep = ls >= min_edge2 && lc >= min_edge2 && ls >= s2 * lc && lc >= s2 * ls;
    }
    if (!keep) continue;
    const Eigen::Matrix4f transform = Fit(g.source, g.cad, sample);
    const int inliers = CountInliers(g, transform, options.inlier_distance);
    if (inliers > 3) found.push_back({transform, inliers});
  }
  // Best supported first; ties keep the order drawn, so the result is deterministic.
  // (Indices are sorted, not the hypotheses: std::stable_sort's temporary buffer
  // ignores the alignment a fixed-size Eigen matrix needs.)
  std::vector<size_t> order(found.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return found[a].inliers > found[b].inliers; });
  // Refit each on its consensus, which averages out a sample's point spacing,
  // and keep it unless it lands on a pose already kept.
  std::vector<PoseHypothesis> distinct;
  const auto near_kept = [&](const Eigen::Matrix4f& t) {
    return std::any_of(distinct.begin(), distinct.end(), [&](const PoseHypothesis& d) {
      const double turn = RotationErrorDeg(d.transform.topLeftCorner<3, 3>().cast<double>(),
                                           t.topLeftCorner<3, 3>().cast<double>());
      return turn < options.distinct_rotation_deg &&
             (d.transform.topRightCorner<3, 1>() - t.topRightCorner<3, 1>()).norm() <
                 options.inlier_distance;
    });
  };
  for (const size_t k : order) {
    if (static_cast<int>(distinct.size()) == options.max_hypotheses) break;
    if (near_kept(found[k].transform))
      continue;  // the cheap test first: most samples repeat a kept pose
    const Eigen::Matrix4f refit =
        Fit(g.source, g.cad, Inliers(g, found[k].transform, options.inlier_distance));
    if (!near_kept(refit))
      distinct.push_back({refit, CountInliers(g, refit, options.inlier_distance)});
  }
  std::vector<size_t> ranked(distinct.size());
  for (size_t k = 0; k < ranked.size(); ++k) ranked[k] = k;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [&](size_t x, size_t y) { return distinct[x].inliers > distinct[y].inliers; });
  std::vector<PoseHypothesis> out;
  for (const size_t k : ranked) out.push_back(distinct[k]);
  return out;
}

}  // namespace r3pm
