#include "evaluation.h"

#include <algorithm>

#include "r3pm/common/random.h"
#include "r3pm/metrics/metrics.h"
#include "r3pm/pipeline/registrar.h"

namespace r3pm::train {
namespace {

EvaluationSummary Summarise(std::vector<double> rre, const std::vector<double>& rte,
                            std::vector<double> ms) {
  EvaluationSummary s;
  s.pairs = static_cast<int>(rre.size());
  if (rre.empty()) return s;
  int ok = 0;
  for (size_t i = 0; i < rre.size(); ++i) {
    s.rre_mean += rre[i];
    s.rte_mean += rte[i];
    ok += rre[i] < 5.0 && rte[i] < 0.05;
  }
  s.rre_mean /= static_cast<double>(rre.size());
  s.rte_mean /= static_cast<double>(rre.size());
  s.success_rate = static_cast<double>(ok) / static_cast<double>(rre.size());
  std::sort(rre.begin(), rre.end());
  std::sort(ms.begin(), ms.end());
  s.rre_median = rre[rre.size() / 2];
  s.ms_median = ms[ms.size() / 2];
  return s;
}

}  // namespace

EvaluationReport Evaluate(const std::filesystem::path& model, const ShapePool& pool,
                          const PairSettings& pair_settings, int count, uint64_t seed,
                          int iterations, Eigen::Index points, int threads) {
  auto net = R3pmNet::Load(model);
  const Registrar registrar(net);
  CadLibrarySettings cad_settings;
  cad_settings.network_points = points;
  NetWorkspace workspace;
  std::vector<double> rre[2], rte[2], ms[2];
  Rng rng(seed);
  for (int i = 0; i < count; ++i) {
    const PoolShape& shape = pool.shapes()[static_cast<size_t>(i) % pool.size()];
    const RegistrationPair pair = MakePair(shape.view(), pair_settings, rng.Next());
    PointCloud target, scan;
    target.points = pair.target;
    scan.points = pair.source;
    const auto cad = CadLibrary::BuildModel("pair", target, 0, net.get(), cad_settings);
    for (int refine = 0; refine < 2; ++refine) {
      RegistrationOptions options;
      options.iterations = iterations;
      options.points = points;
      options.threads = threads;
      options.fine.method = refine ? FineMethod::kGicp : FineMethod::kNone;
      const RegistrationResult r = registrar.Register(scan, *cad, options, &workspace);
      rre[refine].push_back(RotationErrorDeg(pair.source_to_target.topLeftCorner<3, 3>(),
                                             r.transform.topLeftCorner<3, 3>()));
      rte[refine].push_back(TranslationError(pair.source_to_target.topRightCorner<3, 1>(),
                                             r.transform.topRightCorner<3, 1>()));
      ms[refine].push_back(r.times.total_ms);
    }
  }
  return {Summarise(rre[0], rte[0], ms[0]), Summarise(rre[1], rte[1], ms[1])};
}

}  // namespace r3pm::train
