#include "r3pm/inspection/surface_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"

namespace r3pm {
namespace {

// Fewer inliers than this cannot hold the six degrees of freedom.
constexpr Eigen::Index kMinInliers = 6;
// The grid is laid over at most this many times max_points scan points, evenly
// strided, so that its cost does not grow with million-point scans.
constexpr Eigen::Index kPoolFactor = 8;
// The grid's cell is resized until it keeps between 1 and 2 x max_points cells.
constexpr int kGridRounds = 6;
// Damping of the normal equations relative to their mean diagonal: it keeps
// the directions a scan does not constrain (a plate seen from one side slides
// in its plane) still instead of letting round-off move them.
constexpr double kDamping = 1e-6;
// A nearest point farther than this share of the part's size from the foot of
// the perpendicular on its face's plane lies on an edge or corner of the face
// (a few float steps of the closest points' coordinates).
constexpr double kEdgeSlack = 1e-6;
// A start whose rotation is further than this from orthonormal is not rigid.
constexpr double kRigidSlack = 1e-5;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

std::string Format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void Require(bool ok, const std::string& what) {
  if (!ok) throw Error(ErrorCode::kInvalidArgument, "surface fit: " + what);
}

// n evenly strided entries of `from` (all of them when it has no more).
std::vector<Eigen::Index> Strided(const std::vector<Eigen::Index>& from, Eigen::Index n) {
  const auto size = static_cast<Eigen::Index>(from.size());
  if (size <= n) return from;
  std::vector<Eigen::Index> out(static_cast<size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k)
    out[static_cast<size_t>(k)] = from[static_cast<size_t>(k * size / n)];
  return out;
}

// One point per occupied cell of edge `cell` (the one nearest its centre),
// ordered by cell: the same whatever the scan's order.
std::vector<Eigen::Index> GridPick(const Points& scan, const std::vector<Eigen::Index>& pool,
                                   const Eigen::Vector3d& lo, double cell) {
  struct Entry {
    uint64_t key;
    double offset;
    Eigen::Index index;
  };
  std::vector<Entry> entries;
  entries.reserve(pool.size());
  for (const Eigen::Index i : pool) {
    const Eigen::Vector3d position = (scan.col(i).cast<double>() - lo) / cell;
    const Eigen::Vector3d cells = position.array().floor();
    uint64_t key = 0;
    for (int k = 0; k < 3; ++k) key = (key << 21) | static_cast<uint64_t>(cells[k]);
    entries.push_back({key, (position - cells - Eigen::Vector3d::Constant(0.5)).squaredNorm(), i});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    if (a.key != b.key) return a.key < b.key;
    if (a.offset != b.offset) return a.offset < b.offset;
    return a.index < b.index;
  });
  std::vector<Eigen::Index> picks;
  for (size_t k = 0; k < entries.size(); ++k)
    if (k == 0 || entries[k].key != entries[k - 1].key) picks.push_back(entries[k].index);
  return picks;
}

// At most max_points finite scan points, evenly spread over what the scan saw.
std::vector<Eigen::Index> SpreadSample(const Points& scan, Eigen::Index max_points) {
  std::vector<Eigen::Index> finite;
  finite.reserve(static_cast<size_t>(scan.cols()));
  for (Eigen::Index i = 0; i < scan.cols(); ++i)
    if (scan.col(i).allFinite()) finite.push_back(i);
  if (static_cast<Eigen::Index>(finite.size()) <= max_points) return finite;
  const std::vector<Eigen::Index> pool = Strided(finite, kPoolFactor * max_points);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Eigen::Index i : pool) {
    lo = lo.cwiseMin(scan.col(i).cast<double>());
    hi = hi.cwiseMax(scan.col(i).cast<double>());
  }
  const double diagonal = (hi - lo).norm();
  if (!(diagonal > 0)) return Strided(pool, max_points);
  // Cells of a surface: about area / cell^2 of them. The smallest cell keeps
  // every axis's index within the key's 21 bits.
  const double smallest = diagonal / static_cast<double>(1 << 20);
  double cell = diagonal / std::sqrt(static_cast<double>(max_points));
  std::vector<Eigen::Index> picks;
  for (int round = 0; round < kGridRounds; ++round) {
    picks = GridPick(scan, pool, lo, cell);
    const auto n = static_cast<double>(picks.size());
    if (n >= static_cast<double>(max_points) && n <= 2.0 * static_cast<double>(max_points)) break;
    cell = std::max(
        smallest,
        cell * std::clamp(std::sqrt(n / (1.5 * static_cast<double>(max_points))), 0.25, 4.0));
  }
  return Strided(picks, max_points);
}

Eigen::Matrix3d Orthonormalised(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

struct Match {
  Eigen::Vector3d moved;    // the scan point at the current pose
  Eigen::Vector3d closest;  // its nearest point of the surface
  int32_t face = -1;
  double distance = 0;
};

void MatchAll(const SurfaceDistance& surface, const std::vector<Eigen::Vector3d>& points,
              const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, int threads,
              std::vector<Match>& out) {
  out.resize(points.size());
  ParallelFor(static_cast<std::ptrdiff_t>(points.size()), threads,
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i) {
                  Match& m = out[static_cast<size_t>(i)];
                  m.moved = rotation * points[static_cast<size_t>(i)] + translation;
                  const SurfacePoint nearest = surface.Closest(m.moved.cast<float>());
                  m.closest = nearest.closest.cast<double>();
                  m.face = nearest.face;
                  m.distance = (m.moved - m.closest).norm();
                }
              });
}

// How the fit's points lie at one pose, seen with the trim at the floor.
struct AtFloor {
  Eigen::Index inliers = 0;
  double rms = 0;
  double cost = 0;  // mean of min(distance, floor)^2 over every point
};

AtFloor Measure(const std::vector<Match>& matches, double floor) {
  AtFloor out;
  double squares = 0;
  for (const Match& m : matches) {
    if (m.distance <= floor) {
      ++out.inliers;
      squares += m.distance * m.distance;
    }
    const double d = std::min(m.distance, floor);
    out.cost += d * d;
  }
  if (out.inliers > 0) out.rms = std::sqrt(squares / static_cast<double>(out.inliers));
  if (!matches.empty()) out.cost /= static_cast<double>(matches.size());
  return out;
}

// Unit normals of the mesh's faces; zero for a face without area, which then
// gives no plane to fit to.
Eigen::Matrix3Xd FaceNormals(const TriangleMesh& mesh) {
  Eigen::Matrix3Xd normals(3, mesh.faces.cols());
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)).cast<double>();
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f)).cast<double>();
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f)).cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double length = n.norm();
    normals.col(f) = length > 0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
  }
  return normals;
}

}  // namespace

const char* ToString(SurfaceFitStatus status) {
  switch (status) {
    case SurfaceFitStatus::kRefined:
      return "refined";
    case SurfaceFitStatus::kNotBetter:
      return "not-better";
    case SurfaceFitStatus::kPointSurface:
      return "point-surface";
    case SurfaceFitStatus::kTooFewInliers:
      return "too-few-inliers";
  }
  return "unknown";
}

void ValidateSurfaceFitSettings(const SurfaceFitSettings& settings) {
  Require(settings.max_points >= kMinInliers, "max_points must be at least " +
                                                  std::to_string(kMinInliers) + ", got " +
                                                  std::to_string(settings.max_points));
  Require(settings.max_iterations >= 1,
          "max_iterations must be at least 1, got " + std::to_string(settings.max_iterations));
  Require(settings.iterations_per_trim >= 1, "iterations_per_trim must be at least 1, got " +
                                                 std::to_string(settings.iterations_per_trim));
  Require(settings.min_inlier_share >= 0 && settings.min_inlier_share <= 1,
          "min_inlier_share must lie in [0, 1], got " + Format(settings.min_inlier_share));
  Require(std::isfinite(settings.convergence) && settings.convergence >= 0,
          "convergence must be finite and not negative, got " + Format(settings.convergence));
}

SurfaceFitResult FitToSurface(const SurfaceFitInput& input, const SurfaceDistance& surface,
                              const SurfaceFitSettings& settings) {
  ValidateSurfaceFitSettings(settings);
  const double s = input.scan_to_cad_scale;
  Require(std::isfinite(s) && s > 0,
          "scan_to_cad_scale must be positive and finite, got " + Format(s));
  Require(std::isfinite(input.start_trim) && input.start_trim > 0,
          "the start trim must be positive and finite, got " + Format(input.start_trim));
  Require(std::isfinite(input.floor_trim) && input.floor_trim > 0,
          "the floor trim must be positive and finite, got " + Format(input.floor_trim));
  const Eigen::Matrix4d& start = input.transform;
  Require(start.allFinite(), "the transform has non-finite entries");
  const Eigen::Matrix3d start_rotation = start.topLeftCorner<3, 3>();
  Require((start_rotation.transpose() * start_rotation - Eigen::Matrix3d::Identity())
                      .cwiseAbs()
                      .maxCoeff() <= kRigidSlack &&
              start_rotation.determinant() > 0 &&
              start.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)),
          "the transform is not rigid (its rotation must be orthonormal with determinant +1, its "
          "last row 0 0 0 1)");
  const int threads = std::max(1, input.threads);

  SurfaceFitResult result;
  result.transform = start;
  result.floor_trim = input.floor_trim;
  if (surface.kind() == SurfaceKind::kPoints) {
    result.status = SurfaceFitStatus::kPointSurface;
    return result;
  }

  // In the CAD frame and unit, in double: the closest points are float, the
  // pose and the normal equations are not.
  const std::vector<Eigen::Index> sample = SpreadSample(input.scan, settings.max_points);
  std::vector<Eigen::Vector3d> points;
  points.reserve(sample.size());
  for (const Eigen::Index i : sample) points.push_back(s * input.scan.col(i).cast<double>());
  result.points = static_cast<Eigen::Index>(points.size());
  const double floor = input.floor_trim * s;
  double trim = std::max(input.start_trim, input.floor_trim) * s;
  const Eigen::Index needed = std::max<Eigen::Index>(
      kMinInliers, static_cast<Eigen::Index>(
                       std::ceil(settings.min_inlier_share * static_cast<double>(points.size()))));

  const TriangleMesh& mesh = surface.mesh();
  const Eigen::Matrix3Xd normals = FaceNormals(mesh);
  const double size = (mesh.vertices.rowwise().maxCoeff() - mesh.vertices.rowwise().minCoeff())
                          .cast<double>()
                          .norm();
  const double length = size > 0 ? size : 1.0;  // scales the rotation's unknowns to lengths

  Eigen::Matrix3d rotation = Orthonormalised(start_rotation);
  Eigen::Vector3d translation = s * start.topRightCorner<3, 1>();
  std::vector<Match> matches;
  MatchAll(surface, points, rotation, translation, threads, matches);
  const AtFloor before = Measure(matches, floor);
  result.start_inliers = result.inliers = before.inliers;
  result.start_rms = result.rms = before.rms / s;

  bool too_few = false;
  int at_trim = 0;
  for (int iteration = 0; iteration < settings.max_iterations; ++iteration) {
    // Point-to-plane, linearised about the inliers' centroid for small angles:
    // r_i + ((x_i - m) x n_i) . w + n_i . v, with w in units of 1 / length.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::Index inliers = 0;
    for (const Match& m : matches)
      if (m.distance <= trim && !normals.col(m.face).isZero()) {
        centroid += m.moved;
        ++inliers;
      }
    if (inliers < needed) {
      too_few = true;
      break;
    }
    centroid /= static_cast<double>(inliers);
    Matrix6d a = Matrix6d::Zero();
    Vector6d b = Vector6d::Zero();
    for (const Match& m : matches) {
      if (m.distance > trim) continue;
      Eigen::Vector3d n = normals.col(m.face);
      if (n.isZero()) continue;
      // Nearest to an edge or corner of the face: the plane there is the one
      // across the direction to it (the distance's own gradient). The face's
      // normal would flip with the face Embree names at the edge, and the fit
      // would cycle instead of converging.
      const Eigen::Vector3d offset = m.moved - m.closest;
      if ((offset - n.dot(offset) * n).norm() > kEdgeSlack * length) n = offset / m.distance;
      // Element by element: GCC 12 misreads Eigen's vectorised 3-vector copies
      // into a 6-vector as out-of-bounds reads (-Warray-bounds).
      const Eigen::Vector3d arm = (m.moved - centroid).cross(n) / length;
      Vector6d j;
      for (int k = 0; k < 3; ++k) {
        j(k) = arm(k);
        j(3 + k) = n(k);
      }
      a.noalias() += j * j.transpose();
      b.noalias() += j * n.dot(m.moved - m.closest);
    }
    a.diagonal().array() += kDamping * a.trace() / 6.0;
    const Eigen::LDLT<Matrix6d> solver(a);
    const Vector6d delta = -solver.solve(b);
    if (solver.info() != Eigen::Success || !delta.allFinite()) break;
    const Eigen::Vector3d turn = delta.head<3>() / length;
    const Eigen::Vector3d shift = delta.tail<3>();
    const double angle = turn.norm();
    const Eigen::Matrix3d step_rotation =
        angle > 0 ? Eigen::AngleAxisd(angle, turn / angle).toRotationMatrix()
                  : Eigen::Matrix3d::Identity();
    rotation = Orthonormalised(step_rotation * rotation);
    translation = step_rotation * (translation - centroid) + centroid + shift;
    ++result.iterations;
    MatchAll(surface, points, rotation, translation, threads, matches);

    // No point of the part moved more than this.
    const bool converged = angle * length + shift.norm() <= settings.convergence * length;
    ++at_trim;
    if (trim > floor) {
      if (converged || at_trim >= settings.iterations_per_trim) {
        trim = std::max(floor, 0.5 * trim);
        at_trim = 0;
      }
    } else if (converged) {
      break;
    }
  }

  const AtFloor after = Measure(matches, floor);
  if (too_few || after.inliers < needed) {
    result.status = SurfaceFitStatus::kTooFewInliers;
    return result;
  }
  if (!(after.cost <= before.cost)) {
    result.status = SurfaceFitStatus::kNotBetter;
    return result;
  }
  result.status = SurfaceFitStatus::kRefined;
  result.refined = true;
  result.transform.setIdentity();
  result.transform.topLeftCorner<3, 3>() = rotation;
  result.transform.topRightCorner<3, 1>() = translation / s;
  result.inliers = after.inliers;
  result.rms = after.rms / s;
  return result;
}

}  // namespace r3pm
