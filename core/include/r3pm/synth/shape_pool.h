#pragma once
// Shapes to draw registration pairs from: procedural parts by seed range, mesh
// directories (STL/OBJ/OFF/PLY), and point-file directories (e.g. ModelNet40's
// "x,y,z,nx,ny,nz" text files, one class per sub-directory). Every shape is
// normalized to the unit sphere around its centroid, as the protocols require.

#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/synth/pair_generator.h"

namespace r3pm {

struct PoolShape {
  std::string name;      // "part-<seed>", or the file path relative to its directory
  std::string category;  // family/class: the sub-directory name for point files
  TriangleMesh mesh;     // empty for point files
  Points surface;        // dense surface sample (or the file's points), normalized

  PairShape view() const { return {mesh.empty() ? nullptr : &mesh, &surface}; }
};

struct ShapePoolSettings {
  Eigen::Index surface_points = 4096;  // dense sample kept per mesh
  int part_resolution = 48;            // marching grid for procedural parts
  uint64_t sample_seed = 0;
  int threads = 1;
};

class ShapePool {
 public:
  explicit ShapePool(ShapePoolSettings settings = {}) : settings_(settings) {}

  // Procedural parts with seeds [first, first + count).
  void AddGeneratedParts(uint64_t first_seed, int count);
  // Every mesh or point file under `dir` (recursive), skipping files whose
  // category (parent directory name) is in `exclude` / not in `only` (if non-empty).
  // Returns how many shapes were added; unreadable files throw naming the file.
  int AddDirectory(const std::filesystem::path& dir, const std::set<std::string>& exclude = {},
                   const std::set<std::string>& only = {}, int limit = -1);
  void Add(PoolShape shape);

  const std::vector<PoolShape>& shapes() const { return shapes_; }
  size_t size() const { return shapes_.size(); }
  bool empty() const { return shapes_.empty(); }

 private:
  PoolShape FromMesh(std::string name, std::string category, TriangleMesh mesh) const;
  ShapePoolSettings settings_;
  std::vector<PoolShape> shapes_;
};

}  // namespace r3pm
