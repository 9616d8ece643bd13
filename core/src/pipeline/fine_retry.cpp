#include "fine_retry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <optional>

#include "r3pm/common/rigid.h"

namespace r3pm {
namespace {

// Share of `source` within tau of the CAD surface under `estimate`.
double Fitness(const Points& source, const CadModel& cad, const Eigen::Matrix4f& estimate, double tau_cad) {
  const Eigen::Matrix4d to_cad = SimilarityMatrix(cad.normalization.Inverse());
  const Points aligned = TransformPoints(to_cad * estimate.cast<double>(), source);
  const float tau2 = static_cast<float>(tau_cad * tau_cad);
  Eigen::Index inliers = 0;
  for (const Neighbor& n : cad.evaluation_tree.NearestAll(aligned)) inliers += n.squared_distance < tau2;
  return source.cols() > 0 ? static_cast<double>(inliers) / static_cast<double>(source.cols()) : 0.0;
}

// Principal axes of the CAD model (normalized frame): the normals of its plates and
// the directions it is long in, whatever its orientation in its file.
Eigen::Matrix3f PrincipalAxes(const Points& points) {
  const Eigen::Vector3f mean = points.rowwise().mean();
  const Points centred = points.colwise() - mean;
  const Eigen::Matrix3f covariance = centred * centred.transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(covariance).eigenvectors();
}

}  // namespace

FineStageResult RefineWithRetry(const Points& source, const CadModel& cad, const Eigen::Matrix4f& estimate,
                                const FineSettings& settings, double tau_cad, double retry_below) {
  FineStageResult best;
  best.fine = RefineAlignment(source, *cad.fine_target, estimate, settings);
  if (retry_below <= 0) return best;
  best.fitness = Fitness(source, cad, best.fine.transform, tau_cad);
  if (best.fitness >= retry_below) return best;
  // Short probes from the six shifted starts; only the best probe is refined fully,
  // so a retry costs about three GICP runs, not seven.
  const Eigen::Matrix3f axes = PrincipalAxes(cad.fine_points);
  const float step = static_cast<float>(settings.max_correspondence_distance);
  FineSettings probe = settings;
  probe.max_iterations = std::max(5, settings.max_iterations / 3);
  std::optional<FineResult> best_probe;
  double best_probe_fitness = best.fitness;
  for (int axis = 0; axis < 3; ++axis) {
    for (const float sign : {1.0f, -1.0f}) {
      Eigen::Matrix4f start = estimate;
      start.topRightCorner<3, 1>() += sign * step * axes.col(axis);
      FineResult run = RefineAlignment(source, *cad.fine_target, start, probe);
      const double fitness = Fitness(source, cad, run.transform, tau_cad);
      ++best.attempts;
      if (fitness > best_probe_fitness) {
        best_probe_fitness = fitness;
        best_probe = run;
      }
    }
  }
  if (best_probe) {
    FineResult run = RefineAlignment(source, *cad.fine_target, best_probe->transform, settings);
    ++best.attempts;
    const double fitness = Fitness(source, cad, run.transform, tau_cad);
    if (fitness > best.fitness) {
      best.fitness = fitness;
      run.iterations += best_probe->iterations;
      best.fine = run;
    }
  }
  return best;
}

}  // namespace r3pm
