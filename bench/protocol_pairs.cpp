#include <Eigen/Geometry>

#include "bench/bench_pair.h"
#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/common/random.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/self_symmetry.h"

namespace r3pm::bench {

uint64_t PairSeed(uint64_t seed, size_t shape_index) {
  // Two rounds of the splitmix generator decorrelate neighbouring (seed, index) pairs.
  Rng rng(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(shape_index));
  rng.Next();
  return rng.Next();
}

std::vector<BenchPair> MakeProtocolPairs(const ShapePool& pool, const ProtocolRequest& request) {
  if (pool.empty()) throw Error(ErrorCode::kInvalidArgument, "no shapes to make pairs from");
  if (request.seeds.empty()) throw Error(ErrorCode::kInvalidArgument, "no seeds given");
  const size_t shapes =
      request.limit < 0 ? pool.size() : std::min(pool.size(), static_cast<size_t>(request.limit));
  std::vector<BenchPair> pairs;
  pairs.reserve(shapes * request.seeds.size());
  // P2 and P4 register a scan to the CAD part; P1 and P1-partial are cloud-to-cloud by definition.
  std::vector<std::shared_ptr<const TriangleMesh>> meshes(shapes);
  if (request.settings.protocol == PairProtocol::kP2 ||
      request.settings.protocol == PairProtocol::kP4)
    for (size_t i = 0; i < shapes; ++i)
      if (!pool.shapes()[i].mesh.empty())
        meshes[i] = std::make_shared<const TriangleMesh>(pool.shapes()[i].mesh);
  // Once per shape: every seed's pair of it shares the same symmetries.
  std::vector<SelfSymmetry> symmetries(shapes);
  if (request.part_symmetries)
    ParallelFor(static_cast<std::ptrdiff_t>(shapes), request.threads,
                [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                  for (std::ptrdiff_t i = begin; i < end; ++i)
                    symmetries[static_cast<size_t>(i)] =
                        FindSelfSymmetries(pool.shapes()[static_cast<size_t>(i)].surface,
                                           {.size_slack = kMeshSymmetrySlack});
                });
  for (size_t s = 0; s < request.seeds.size(); ++s) {
    for (size_t i = 0; i < shapes; ++i) {
      const PoolShape& shape = pool.shapes()[i];
      RegistrationPair pair =
          MakePair(shape.view(), request.settings, PairSeed(request.seeds[s], i));
      BenchPair b;
      b.name = shape.name + "#" + std::to_string(request.seeds[s]);
      b.shape = shape.name;
      b.seed_index = static_cast<int>(s);
      b.source = std::move(pair.source);
      b.target = std::move(pair.target);
      b.ground_truth = {pair.source_to_target};
      if (request.part_symmetries) {
        const SelfSymmetry& symmetry = symmetries[i];
        b.ground_truth.clear();
        for (const Eigen::Matrix4d& self_map : symmetry.transforms)
          b.ground_truth.push_back(self_map * pair.source_to_target);
        if (symmetry.revolution_axis) {
          b.symmetry_axis = symmetry.revolution_axis;
          b.centring = Centring::kCadCentroid;
          b.centre = Centroid(shape.surface).cast<double>();
        }
      }
      // A depth frame lies where the camera saw the part, metres from the frame's
      // origin: there the transform's translation mixes a rotation error with
      // its lever arm, so RTE is the error of the part's centroid, as on real
      // scans (docs/ARCHITECTURE.md §6).
      if (request.settings.protocol == PairProtocol::kP4 && !b.centre) {
        b.centring = Centring::kCadCentroid;
        b.centre = Centroid(shape.surface).cast<double>();
      }
      b.initial_rotation_deg = pair.rotation_deg;
      b.cad_mesh = meshes[i];  // P2's target is a sample of this mesh, in the same frame
      pairs.push_back(std::move(b));
    }
  }
  return pairs;
}

}  // namespace r3pm::bench
