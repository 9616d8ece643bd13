#include "r3pm/synth/shape_pool.h"

#include <algorithm>
#include <cctype>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/synth/cad_parts.h"

namespace r3pm {
namespace {

std::string Lowercase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsMeshExtension(const std::string& ext) {
  return ext == ".stl" || ext == ".obj" || ext == ".off";
}
bool IsCloudExtension(const std::string& ext) {
  return ext == ".txt" || ext == ".xyz" || ext == ".csv" || ext == ".pts" || ext == ".pcd";
}

}  // namespace

PoolShape ShapePool::FromMesh(std::string name, std::string category, TriangleMesh mesh) const {
  PoolShape shape;
  shape.name = std::move(name);
  shape.category = std::move(category);
  // Normalize by the surface sample, not the vertices: vertex density is arbitrary.
  PointCloud dense = SampleSurfaceUniform(mesh, settings_.surface_points, settings_.sample_seed);
  const Similarity n = UnitSphereNormalization(dense.points);
  mesh.vertices = n.Apply(mesh.vertices);
  shape.surface = n.Apply(dense.points);
  shape.mesh = std::move(mesh);
  return shape;
}

void ShapePool::AddGeneratedParts(uint64_t first_seed, int count) {
  if (count < 0) throw Error(ErrorCode::kInvalidArgument, "generated part count must be >= 0");
  std::vector<PoolShape> made(static_cast<size_t>(count));
  ParallelFor(count, settings_.threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      const uint64_t seed = first_seed + static_cast<uint64_t>(i);
      made[static_cast<size_t>(i)] = FromMesh("part-" + std::to_string(seed), "generated",
                                              GenerateRandomPart(seed, settings_.part_resolution));
    }
  });
  for (auto& s : made) shapes_.push_back(std::move(s));
}

int ShapePool::AddDirectory(const std::filesystem::path& dir, const std::set<std::string>& exclude,
                            const std::set<std::string>& only, int limit) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw Error(ErrorCode::kNotFound, "shape directory " + dir.string() + " does not exist");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = Lowercase(entry.path().extension().string());
    const std::string stem = Lowercase(entry.path().stem().string());
    if (stem == "readme" || stem == "source" || stem == "units" || stem.rfind("license", 0) == 0)
      continue;
    if (!IsMeshExtension(ext) && !IsCloudExtension(ext) && ext != ".ply") continue;
    const std::string category =
        entry.path().parent_path() == dir ? "" : entry.path().parent_path().filename().string();
    if (exclude.count(category) || (!only.empty() && !only.count(category))) continue;
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (limit >= 0 && files.size() > static_cast<size_t>(limit))
    files.resize(static_cast<size_t>(limit));
  std::vector<PoolShape> made(files.size());
  ParallelFor(static_cast<std::ptrdiff_t>(files.size()), settings_.threads,
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i) {
                  const auto& file = files[static_cast<size_t>(i)];
                  const std::string name = std::filesystem::relative(file, dir).string();
                  const std::string category =
                      file.parent_path() == dir ? "" : file.parent_path().filename().string();
                  if (HasFaces(file)) {
                    made[static_cast<size_t>(i)] = FromMesh(name, category, ReadMesh(file));
                  } else {
                    PointCloud cloud = ReadPointCloud(file);
                    DropNonFinite(cloud);
                    if (cloud.size() < 16)
                      throw Error(ErrorCode::kInvalidArgument,
                                  file.string() + ": fewer than 16 valid points");
                    PoolShape shape;
                    shape.name = name;
                    shape.category = category;
                    shape.surface = UnitSphereNormalization(cloud.points).Apply(cloud.points);
                    made[static_cast<size_t>(i)] = std::move(shape);
                  }
                }
              });
  for (auto& s : made) shapes_.push_back(std::move(s));
  return static_cast<int>(files.size());
}

void ShapePool::Add(PoolShape shape) {
  shapes_.push_back(std::move(shape));
}

}  // namespace r3pm
