#pragma once
// P3, real scans: a manifest lists scan / CAD pairs with their known poses, so any
// real dataset plugs into the benchmark by writing one. Format: bench/README.md.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_pair.h"
#include "r3pm/common/units.h"

namespace r3pm::bench {

struct ManifestEntry {
  std::filesystem::path scan;  // resolved against the manifest's root
  std::filesystem::path cad;
  LengthUnit scan_unit = LengthUnit::kMillimetre;
  LengthUnit cad_unit = LengthUnit::kMillimetre;
  Centring centring = Centring::kCadCentroid;
  std::vector<Eigen::Matrix4d> poses;            // scan -> CAD, in CAD units; at least one
  std::optional<Eigen::Vector3d> symmetry_axis;  // CAD frame, unit length
};

struct Manifest {
  std::string name;
  std::filesystem::path root;  // data directory the entries' paths are relative to
  std::vector<ManifestEntry> entries;
};

// Reads and checks a manifest; relative paths resolve against `root`, which itself
// resolves against the manifest's directory. A pose is {"matrix": [16 numbers,
// row-major]}, {"file": a 4x4 text file as `r3pm register --initial-guess` reads},
// or {"bun_conf": FILE}. Poses given as {"bun_conf": FILE} are
// read from a Stanford-style .conf ("bmesh <scan> tx ty tz qx qy qz qw"), whose
// convention is p_cad = R(q)^T p_scan + t (the conjugate quaternion; see
// StanfordConfPose). Throws r3pm::Error naming the manifest, the entry and the field.
Manifest ReadManifest(const std::filesystem::path& path);

// The scan -> world pose of one "bmesh" line: [R(q)^T | t] with q = (qx, qy, qz, qw)
// as written and R(q) the Hamilton rotation matrix.
Eigen::Matrix4d StanfordConfPose(const Eigen::Vector3d& t, const Eigen::Vector4d& q_xyzw);

struct P3Settings {
  double max_rotation_deg = 45.0;      // perturbation of the ground-truth pose
  double max_translation = 0.5;        // unit-sphere units
  Eigen::Index target_points = 16384;  // CAD surface sample the methods and scores use
};

// One pair per (seed, entry): the scan is put on the CAD model with its ground
// truth, then moved by a random rotation (integer Euler angles in [0, max]) and
// translation; the methods must undo that move. Coordinates are the CAD model's
// unit sphere (ARCHITECTURE §6 success thresholds apply as on P1).
std::vector<BenchPair> MakeP3Pairs(const Manifest& manifest, const P3Settings& settings,
                                   const std::vector<uint64_t>& seeds, int limit);

}  // namespace r3pm::bench
