#pragma once
// One registration problem of the benchmark: what every method is given and the
// answer it is scored against. All protocols are brought to the same footing:
// coordinates in the target's unit sphere, so the success thresholds (RRE < 5 deg,
// RTE < 0.05) and Chamfer mean the same on synthetic and on real data.

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/shape_pool.h"

namespace r3pm::bench {

// How RTE is measured. kTransform: ||t_gt - t_est|| (the synthetic protocols).
// kCadCentroid: the error of the CAD centroid's position in the scan frame,
// ||T_gt^-1 c - T_est^-1 c|| (ARCHITECTURE §6, real scans), which does not depend
// on where the scan's frame happens to have its origin.
enum class Centring { kTransform, kCadCentroid };

struct BenchPair {
  std::string name;    // shape (and scan) name
  std::string shape;   // shape id, for per-shape tables
  int seed_index = 0;  // which of --seeds this pair belongs to
  Points source;       // the scan, in its own frame
  Points target;       // the CAD / target surface
  // The CAD mesh in target coordinates, when the shape has one: r3pm builds its
  // CAD model from it as the service does from a CAD file (a dense evaluation
  // sample, so its fitness means what it means in production).
  std::shared_ptr<const TriangleMesh> cad_mesh;
  // Source -> target; several when the part has equally valid poses (symmetry).
  std::vector<Eigen::Matrix4d> ground_truth;
  double initial_rotation_deg = 0;  // angle of the (closest) ground-truth rotation
  Centring centring = Centring::kTransform;
  // Turned parts: the symmetry axis in the target frame. Any rotation about it is
  // correct, so rotation is scored by the direction of the axis alone.
  std::optional<Eigen::Vector3d> symmetry_axis;
  // The point whose error is RTE under kCadCentroid (target frame); the target's
  // centroid when unset. A turned part's must lie on its axis.
  std::optional<Eigen::Vector3d> centre;
};

struct ProtocolRequest {
  PairSettings settings;
  std::vector<uint64_t> seeds;  // one pass over the shapes per seed
  int limit = -1;               // shapes per seed (-1: all)
  // Score against every pose the shape's verified self-symmetries make equally
  // valid (FindSelfSymmetries on its dense surface), not the generated one alone.
  bool part_symmetries = true;
  int threads = 1;  // for the symmetry search
};

// Pairs of P1 / P1-partial / P2 over `pool`: for seed s and shape i the pair is
// MakePair(shape i, settings, PairSeed(s, i)), so a pair is reproducible from
// (seed, shape) alone, bit for bit, whatever --limit is. With part_symmetries,
// pair.ground_truth holds S * T for every self-symmetry S of the shape (and a
// turned shape is scored by its axis, its RTE at its centroid).
std::vector<BenchPair> MakeProtocolPairs(const ShapePool& pool, const ProtocolRequest& request);
uint64_t PairSeed(uint64_t seed, size_t shape_index);

}  // namespace r3pm::bench
