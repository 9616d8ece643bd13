#include "r3pm/geometry/sampling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"

namespace r3pm {
namespace {

// Even sampling draws this many uniform candidates per requested point; 4x is
// where farthest-point thinning gets close to a Poisson-disk spacing.
constexpr Eigen::Index kEvenOversampling = 4;

void CheckMesh(const TriangleMesh& mesh, const char* caller) {
  const Eigen::Index vertices = mesh.vertices.cols();
  for (Eigen::Index v = 0; v < vertices; ++v)
    if (!mesh.vertices.col(v).allFinite())
      throw Error(ErrorCode::kInvalidArgument, std::string(caller) + ": mesh vertex " +
                                                   std::to_string(v) +
                                                   " has a non-finite coordinate");
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.faces(c, f);
      if (v < 0 || v >= vertices)
        throw Error(ErrorCode::kInvalidArgument, std::string(caller) + ": mesh face " +
                                                     std::to_string(f) + " refers to vertex " +
                                                     std::to_string(v) + " but the mesh has " +
                                                     std::to_string(vertices) + " vertices");
    }
}

Eigen::Vector3d Corner(const TriangleMesh& mesh, Eigen::Index face, int corner) {
  return mesh.vertices.col(mesh.faces(corner, face)).cast<double>();
}

// Twice the area, as a vector normal to the face (counter-clockwise winding).
Eigen::Vector3d FaceCross(const TriangleMesh& mesh, Eigen::Index face) {
  const Eigen::Vector3d a = Corner(mesh, face, 0);
  return (Corner(mesh, face, 1) - a).cross(Corner(mesh, face, 2) - a);
}

void CheckFinite(const Points& points, const char* caller) {
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      throw Error(
          ErrorCode::kInvalidArgument,
          std::string(caller) + ": point " + std::to_string(i) + " has a non-finite coordinate");
}

}  // namespace

double SurfaceArea(const TriangleMesh& mesh) {
  CheckMesh(mesh, "SurfaceArea");
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) area += 0.5 * FaceCross(mesh, f).norm();
  return area;
}

PointCloud SampleSurfaceUniform(const TriangleMesh& mesh, Eigen::Index n, uint64_t seed) {
  if (n <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSurfaceUniform: sample count must be positive, got " + std::to_string(n));
  if (mesh.empty())
    throw Error(ErrorCode::kInvalidArgument, "SampleSurfaceUniform: mesh has no faces");
  CheckMesh(mesh, "SampleSurfaceUniform");

  const Eigen::Index faces = mesh.faces.cols();
  std::vector<double> cumulative(static_cast<size_t>(faces));
  double total = 0.0;
  Eigen::Index last_positive = -1;
  for (Eigen::Index f = 0; f < faces; ++f) {
    const double area = 0.5 * FaceCross(mesh, f).norm();
    total += area;
    cumulative[static_cast<size_t>(f)] = total;
    if (area > 0.0) last_positive = f;
  }
  if (!(total > 0.0) || !std::isfinite(total))
    throw Error(ErrorCode::kInvalidArgument, "SampleSurfaceUniform: mesh surface area is " +
                                                 std::to_string(total) + " (all " +
                                                 std::to_string(faces) + " faces degenerate?)");

  Rng rng(seed);
  PointCloud cloud;
  cloud.points.resize(3, n);
  cloud.normals.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    // upper_bound picks face f with cumulative[f-1] <= r < cumulative[f], so a
    // zero-area face (an empty interval) is never chosen.
    const double r = rng.Uniform() * total;
    auto face = static_cast<Eigen::Index>(
        std::upper_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin());
    if (face >= faces) face = last_positive;  // r rounded up to total
    // Uniform barycentric point: sqrt on the first draw keeps the density flat
    // (Osada et al. 2002, "Shape distributions").
    const double r1 = std::sqrt(rng.Uniform());
    const double r2 = rng.Uniform();
    const Eigen::Vector3d p = (1.0 - r1) * Corner(mesh, face, 0) +
                              r1 * (1.0 - r2) * Corner(mesh, face, 1) +
                              r1 * r2 * Corner(mesh, face, 2);
    cloud.points.col(i) = p.cast<float>();
    cloud.normals.col(i) = FaceCross(mesh, face).normalized().cast<float>();
  }
  return cloud;
}

PointCloud SampleSurfaceEven(const TriangleMesh& mesh, Eigen::Index n, uint64_t seed) {
  if (n <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSurfaceEven: sample count must be positive, got " + std::to_string(n));
  if (n > std::numeric_limits<Eigen::Index>::max() / kEvenOversampling)
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSurfaceEven: sample count " + std::to_string(n) + " is too large");
  const PointCloud candidates = SampleSurfaceUniform(mesh, kEvenOversampling * n, seed);
  // A different stream for the first farthest point than for the candidates.
  return Select(candidates,
                FarthestPointIndices(candidates.points, n, seed ^ 0xD1B54A32D192ED03ULL));
}

std::vector<Eigen::Index> FarthestPointIndices(const Points& points, Eigen::Index n,
                                               uint64_t seed) {
  if (n <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "FarthestPointIndices: count must be positive, got " + std::to_string(n));
  const Eigen::Index count = points.cols();
  std::vector<Eigen::Index> chosen;
  if (n >= count) {
    chosen.resize(static_cast<size_t>(count));
    std::iota(chosen.begin(), chosen.end(), Eigen::Index{0});
    return chosen;
  }
  CheckFinite(points, "FarthestPointIndices");

  // Squared distance of each point to the chosen set; chosen points get -1 so
  // that duplicates (distance 0) are never chosen twice. Coordinates and
  // distances in separate arrays, so that each round's update and maximum vectorize.
  const Eigen::ArrayXf x = points.row(0).transpose().array();
  const Eigen::ArrayXf y = points.row(1).transpose().array();
  const Eigen::ArrayXf z = points.row(2).transpose().array();
  Eigen::ArrayXf distance = Eigen::ArrayXf::Constant(count, std::numeric_limits<float>::infinity());
  chosen.reserve(static_cast<size_t>(n));
  Rng rng(seed);
  auto current = static_cast<Eigen::Index>(rng.UniformInt(0, count - 1));
  for (Eigen::Index k = 0; k < n; ++k) {
    chosen.push_back(current);
    distance[current] = -1.0f;
    if (k + 1 == n) break;
    distance = distance.min((x - x[current]).square() + (y - y[current]).square() +
                            (z - z[current]).square());
    // The first point at the largest distance, as a sequential scan would pick.
    const float farthest = distance.maxCoeff();
    const float* d = distance.data();
    current = std::find(d, d + count, farthest) - d;
  }
  return chosen;
}

std::vector<Eigen::Index> RandomIndices(Eigen::Index count, Eigen::Index n, uint64_t seed) {
  if (count < 0 || n < 0 || n > count)
    throw Error(ErrorCode::kInvalidArgument, "RandomIndices: cannot draw " + std::to_string(n) +
                                                 " distinct indices from " + std::to_string(count));
  std::vector<Eigen::Index> pool(static_cast<size_t>(count));
  std::iota(pool.begin(), pool.end(), Eigen::Index{0});
  Rng rng(seed);
  // Partial Fisher-Yates: the first n slots end up a uniform sample.
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto j = static_cast<Eigen::Index>(rng.UniformInt(i, count - 1));
    std::swap(pool[static_cast<size_t>(i)], pool[static_cast<size_t>(j)]);
  }
  pool.resize(static_cast<size_t>(n));
  return pool;
}

Points EvenlySpacedColumns(const Points& points, Eigen::Index count) {
  if (count <= 0)
    throw Error(ErrorCode::kInvalidArgument,
                "EvenlySpacedColumns: count must be positive, got " + std::to_string(count));
  if (points.cols() <= count) return points;
  Points out(3, count);
  for (Eigen::Index i = 0; i < count; ++i) out.col(i) = points.col(i * points.cols() / count);
  return out;
}

PointCloud Select(const PointCloud& cloud, const std::vector<Eigen::Index>& indices) {
  const bool normals = cloud.has_normals();
  PointCloud out;
  out.points.resize(3, static_cast<Eigen::Index>(indices.size()));
  if (normals) out.normals.resize(3, static_cast<Eigen::Index>(indices.size()));
  for (size_t k = 0; k < indices.size(); ++k) {
    const Eigen::Index i = indices[k];
    if (i < 0 || i >= cloud.size())
      throw Error(ErrorCode::kInvalidArgument, "Select: index " + std::to_string(i) +
                                                   " is outside the cloud of " +
                                                   std::to_string(cloud.size()) + " points");
    const auto col = static_cast<Eigen::Index>(k);
    out.points.col(col) = cloud.points.col(i);
    if (normals) out.normals.col(col) = cloud.normals.col(i);
  }
  return out;
}

}  // namespace r3pm
