#include "training_data.h"

#include <cstring>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"

namespace r3pm::train {

PairSettings TrainingPairSettings(PairProtocol protocol, Eigen::Index points,
                                  double max_rotation_deg) {
  PairSettings s = ProtocolSettings(protocol, max_rotation_deg);
  s.source_points = points;
  s.target_points = points;
  s.integer_angles = false;
  return s;
}

Batch Stack(const std::vector<RegistrationPair>& pairs) {
  if (pairs.empty()) throw Error(ErrorCode::kInvalidArgument, "empty batch");
  const auto b = static_cast<int64_t>(pairs.size());
  const int64_t n = pairs[0].source.cols(), m = pairs[0].target.cols();
  Batch batch;
  batch.source = torch::empty({b, n, 3});
  batch.target = torch::empty({b, m, 3});
  batch.gt = torch::empty({b, 3, 4});
  for (int64_t i = 0; i < b; ++i) {
    const auto& p = pairs[static_cast<size_t>(i)];
    // Points are 3 x N column-major: the same memory as N x 3 row-major.
    std::memcpy(batch.source[i].data_ptr<float>(), p.source.data(),
                sizeof(float) * 3 * static_cast<size_t>(n));
    std::memcpy(batch.target[i].data_ptr<float>(), p.target.data(),
                sizeof(float) * 3 * static_cast<size_t>(m));
    float* gt = batch.gt[i].data_ptr<float>();  // 3 x 4 row-major
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) gt[r * 4 + c] = static_cast<float>(p.source_to_target(r, c));
  }
  return batch;
}

Batch MakeBatch(const ShapePool& pool, const AugmentationMix& mix, int batch_size,
                Eigen::Index points, uint64_t seed, int64_t index) {
  if (pool.empty()) throw Error(ErrorCode::kInvalidArgument, "no training shapes");
  Rng rng(seed * 0x100000001B3ULL + static_cast<uint64_t>(index));
  std::vector<RegistrationPair> pairs;
  const double total = mix.p1 + mix.p1_partial + mix.p2;
  for (int i = 0; i < batch_size; ++i) {
    const PoolShape& shape = pool.shapes()[static_cast<size_t>(
        rng.UniformInt(0, static_cast<int64_t>(pool.size()) - 1))];
    const double u = rng.Uniform() * total;
    PairProtocol protocol = u < mix.p1                    ? PairProtocol::kP1
                            : u < mix.p1 + mix.p1_partial ? PairProtocol::kP1Partial
                                                          : PairProtocol::kP2;
    if (protocol == PairProtocol::kP2 && shape.mesh.empty()) protocol = PairProtocol::kP1Partial;
    pairs.push_back(MakePair(
        shape.view(), TrainingPairSettings(protocol, points, mix.max_rotation_deg), rng.Next()));
  }
  return Stack(pairs);
}

}  // namespace r3pm::train
