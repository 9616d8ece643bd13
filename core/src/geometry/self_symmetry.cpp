#include "r3pm/geometry/self_symmetry.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/preprocess.h"

namespace r3pm {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr Eigen::Index kMinPoints = 64;
constexpr Eigen::Index kMaxQueryPoints =
    1024;                                    // the half that is turned; the rest is the reference
constexpr Eigen::Index kScreenPoints = 192;  // a cheap first look at each 1-degree flip axis
constexpr double kScreenRatio = 3.0;         // flip axes worth refining
constexpr int kTangentNeighbours = 8;        // the local plane of a query point, for the baseline
constexpr double kJitterReach = 0.5;         // of the 8th neighbour's distance
constexpr double kSameRotationDeg = 3.0;     // refined copies of one symmetry land this close
constexpr int kMaxOrder = 36;                // n-fold axes up to a 36-tooth gear
constexpr double kFarBaselines =
    3.0;  // "off the surface": P(d > 3 mean) is ~0.1 % for a uniform sample
constexpr size_t kMaxSymmetries = 240;  // closure stops here (a 120-fold dihedral group)
// Turns that no finite symmetry of order <= 360 shares: if all of them map the
// part onto itself, it is a solid of revolution.
constexpr double kRevolutionProbesDeg[] = {23, 61, 97, 141, 199, 263, 317};

double RotationAngleDeg(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / kPi;
}

Eigen::Matrix3d Turn(const Eigen::Vector3d& axis, double deg) {
  return Eigen::AngleAxisd(deg * kPi / 180.0, axis.normalized()).toRotationMatrix();
}

// The sample split into a turned half and a reference half, centred on the centroid
// (every self-map of a solid fixes its centroid, so candidates are pure rotations).
class SymmetryCheck {
 public:
  SymmetryCheck(const Points& centred, uint64_t seed, double size_slack)
      : slack_(size_slack *
               std::sqrt(centred.squaredNorm() / static_cast<double>(centred.cols()))) {
    std::vector<Eigen::Index> order(static_cast<size_t>(centred.cols()));
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<Eigen::Index>(i);
    Rng rng(seed);
    for (size_t i = order.size() - 1; i > 0; --i)
      std::swap(order[i], order[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(i)))]);
    const Eigen::Index queries = std::min(kMaxQueryPoints, centred.cols() / 2);
    query_.resize(3, queries);
    Points reference(3, centred.cols() - queries);
    for (Eigen::Index i = 0; i < centred.cols(); ++i) {
      const auto col = centred.col(order[static_cast<size_t>(i)]);
      if (i < queries)
        query_.col(i) = col;
      else
        reference.col(i - queries) = col;
    }
    reference_ = KdTree(std::move(reference));
    // What an exact symmetry achieves: the distance to the reference of points
    // lying on the surface at places unrelated to the sample. The query points
    // themselves are not that when the sample is evenly spaced (blue noise, a
    // farthest-point sample): each sits as far from its neighbours as it can, so
    // their own distance overstates the baseline and any turn looks good. Each
    // query point is therefore moved to a uniform place in a disc of its tangent
    // plane (from its 8 nearest reference points), of half the 8th neighbour's
    // distance: far enough to forget the spacing, near enough to stay on the surface.
    Points jittered(3, queries);
    for (Eigen::Index i = 0; i < queries; ++i) {
      const Eigen::Vector3f q = query_.col(i);
      const std::vector<Neighbor> near = reference_.KNearest(q, kTangentNeighbours);
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      for (const Neighbor& n : near) mean += reference_.points().col(n.index);
      mean /= static_cast<float>(near.size());
      Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
      for (const Neighbor& n : near) {
        const Eigen::Vector3f d = reference_.points().col(n.index) - mean;
        scatter += d * d.transpose();
      }
      const Eigen::Matrix3f frame =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(scatter).eigenvectors();
      const double angle = 2 * kPi * rng.Uniform();
      const double radius =
          kJitterReach *
          std::sqrt(static_cast<double>(near.back().squared_distance) * rng.Uniform());
      jittered.col(i) = q + static_cast<float>(radius * std::cos(angle)) * frame.col(2) +
                        static_cast<float>(radius * std::sin(angle)) * frame.col(1);
    }
    baseline_ = Measure(Eigen::Matrix3f::Identity(), jittered, queries, 0.0).mean;
    if (!(baseline_ > 0.0))
      throw Error(ErrorCode::kInvalidArgument,
                  "FindSelfSymmetries: the sample has repeated points only");
  }

  // Mean distance of the turned sample to the surface, in baselines.
  double Ratio(const Eigen::Matrix3d& r, bool screen = false) const {
    const Eigen::Index count = screen ? std::min(kScreenPoints, query_.cols()) : query_.cols();
    return Measure(r.cast<float>(), query_, count, 0.0).mean / baseline_;
  }

  // The whole check. The mean alone would pass a shaft turned about its axis with
  // its keyway elsewhere: the keyway is a few percent of the surface. So the
  // share of turned points off the surface (farther than kFarBaselines) is
  // bounded too; randomly placed surface points have almost none.
  bool Confirms(const Eigen::Matrix3d& r, const SelfSymmetryOptions& options) const {
    const Stats s =
        Measure(r.cast<float>(), query_, query_.cols(), kFarBaselines * baseline_ + slack_);
    return s.mean <= options.tolerance * baseline_ + slack_ &&
           s.far_share <= options.max_off_surface;
  }

 private:
  struct Stats {
    double mean = 0;       // distance to the reference
    double far_share = 0;  // of points farther than `far`
  };

  // Distances of the first `count` points of `points`, turned by `r`, to the reference.
  Stats Measure(const Eigen::Matrix3f& r, const Points& points, Eigen::Index count,
                double far) const {
    const double far_squared = far * far;
    double sum = 0;
    Eigen::Index beyond = 0;
    for (Eigen::Index i = 0; i < count; ++i) {
      const double d2 = reference_.Nearest(r * points.col(i)).squared_distance;
      sum += std::sqrt(d2);
      beyond += d2 > far_squared;
    }
    const auto n = static_cast<double>(count);
    return {sum / n, static_cast<double>(beyond) / n};
  }

  Points query_;
  KdTree reference_;
  double slack_ = 0;  // SelfSymmetryOptions::size_slack of the RMS radius
  double baseline_ = 0;
};

class SymmetrySet {
 public:
  SymmetrySet(const SymmetryCheck& check, const SelfSymmetryOptions& options)
      : check_(check), options_(options) {
    found_.push_back(Eigen::Matrix3d::Identity());
  }

  bool Contains(const Eigen::Matrix3d& r) const {
    return std::any_of(found_.begin(), found_.end(), [&](const Eigen::Matrix3d& f) {
      return RotationAngleDeg(f.transpose() * r) < kSameRotationDeg;
    });
  }

  // Keeps `r` if the sample confirms it. True if kept or already known.
  bool Offer(const Eigen::Matrix3d& r) {
    if (Contains(r)) return true;
    if (!check_.Confirms(r, options_)) return false;
    found_.push_back(r);
    return true;
  }

  // A group is closed under composition: products of found symmetries are
  // candidates too (the half turns of D2 from two of them, say).
  void Close() {
    for (size_t i = 1; i < found_.size() && found_.size() < kMaxSymmetries; ++i)
      for (size_t j = 1; j <= i && found_.size() < kMaxSymmetries; ++j)
        Offer(found_[i] * found_[j]);
  }

  const std::vector<Eigen::Matrix3d>& found() const { return found_; }

 private:
  const SymmetryCheck& check_;
  const SelfSymmetryOptions& options_;
  std::vector<Eigen::Matrix3d> found_;
};

// The axis of a confirmed turn by `deg`, refined by pattern search on the mean
// distance over tilts towards two perpendicular directions, from 1 degree down to
// 0.03. A principal axis from a few thousand samples is about a degree off
// (the moments' sampling noise over their gap); the symmetry is far sharper.
Eigen::Vector3d RefineAxis(const SymmetryCheck& check, Eigen::Vector3d axis, double deg) {
  double best = check.Ratio(Turn(axis, deg));
  for (double step = 1.0; step > 0.03; step /= 2) {
    for (bool improved = true; improved;) {
      improved = false;
      const Eigen::Vector3d p = axis.unitOrthogonal(), q = axis.cross(p);
      for (const Eigen::Vector3d& tilt_axis : {p, q})
        for (const double sign : {1.0, -1.0}) {
          const Eigen::Vector3d tilted = Turn(tilt_axis, sign * step) * axis;
          if (const double r = check.Ratio(Turn(tilted, deg)); r < best)
            best = r, axis = tilted, improved = true;
        }
    }
  }
  return axis.normalized();
}

// The symmetries about a principal axis whose two perpendicular moments are
// equal: an n-fold axis (the n turns by 360/n degrees, tested at their exact
// angles) and, if the part also has a half-turn axis perpendicular to it (a
// dihedral group), the n such axes 180/n degrees apart. Candidates are tested as
// exact group elements, not refined one by one: a small turn of a flat face
// slides it within itself, so a refined "symmetry" a few degrees off a true one
// would pass as well.
void AddAxialSymmetries(const SymmetryCheck& check, SymmetrySet& set,
                        const SelfSymmetryOptions& options, Eigen::Vector3d axis) {
  // The highest order whose every turn is confirmed: a smooth part passes a
  // 10-degree turn alone far more easily than all 35 of a 36-fold axis.
  int order = 1;
  for (int n = kMaxOrder; n >= 2 && order == 1; --n) {
    bool all = true;
    for (int k = 1; k <= n / 2 && all; ++k)
      all = check.Confirms(Turn(axis, 360.0 * k / n), options);
    if (all) order = n;
  }
  if (order > 1) axis = RefineAxis(check, axis, 360.0 * (order / 2) / order);
  for (int k = 1; k < order; ++k) set.Offer(Turn(axis, 360.0 * k / order));
  const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);

  const auto flip = [&](double deg) {
    return Turn(std::cos(deg * kPi / 180.0) * u + std::sin(deg * kPi / 180.0) * v, 180.0);
  };
  // The flip axis: the best 1-degree step, then bisection on the mean distance
  // (a flip axis 0.5 degrees off moves the rim by about twice the sampling gap).
  double best = 0, best_ratio = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 180; ++step)
    if (const double r = check.Ratio(flip(step), /*screen=*/true); r < best_ratio)
      best = step, best_ratio = r;
  if (best_ratio >= kScreenRatio) return;
  double here = check.Ratio(flip(best));
  for (double step = 0.5; step > 0.01; step /= 2) {
    const double below = check.Ratio(flip(best - step)), above = check.Ratio(flip(best + step));
    if (below < here && below <= above)
      best -= step, here = below;
    else if (above < here)
      best += step, here = above;
  }
  if (!set.Offer(flip(best))) return;
  for (int k = 1; k < order; ++k) set.Offer(flip(best + 180.0 * k / order));
}

}  // namespace

SelfSymmetry FindSelfSymmetries(const Points& surface, const SelfSymmetryOptions& options) {
  if (!(options.tolerance >= 1.0 && options.tolerance <= 4.0))
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: tolerance must be in [1, 4], got " +
                    std::to_string(options.tolerance));
  if (!(options.max_off_surface >= 0.0 && options.max_off_surface <= 0.2))
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: max_off_surface must be in [0, 0.2], got " +
                    std::to_string(options.max_off_surface));
  if (!(options.equal_moments > 0.0 && options.equal_moments <= 0.5))
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: equal_moments must be in (0, 0.5], got " +
                    std::to_string(options.equal_moments));
  if (!(options.size_slack >= 0.0 && options.size_slack <= 0.05))
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: size_slack must be in [0, 0.05], got " +
                    std::to_string(options.size_slack));
  if (surface.cols() < kMinPoints)
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: need at least " + std::to_string(kMinPoints) +
                    " surface points, got " + std::to_string(surface.cols()));
  if (!surface.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: the surface sample has a non-finite coordinate");

  const Eigen::Vector3f centroid = Centroid(surface);
  const Points centred = surface.colwise() - centroid;
  const Eigen::Matrix3d moments = (centred.cast<double>() * centred.cast<double>().transpose()) /
                                  static_cast<double>(centred.cols());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(moments);
  const Eigen::Vector3d lambda = eigen.eigenvalues();  // ascending
  if (!(lambda(1) > 1e-12 * lambda(2)))
    throw Error(ErrorCode::kInvalidArgument,
                "FindSelfSymmetries: the surface sample lies on one line");

  const SymmetryCheck check(centred, options.seed, options.size_slack);
  SymmetrySet set(check, options);
  SelfSymmetry result;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d axis = eigen.eigenvectors().col(i);
    if (check.Confirms(Turn(axis, 180.0), options))
      set.Offer(Turn(RefineAxis(check, axis, 180.0), 180.0));
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const double gap = std::abs(lambda(j) - lambda(k)) / std::max(lambda(j), lambda(k));
    if (gap > options.equal_moments) continue;
    const bool turned =
        !result.revolution_axis &&
        std::all_of(std::begin(kRevolutionProbesDeg), std::end(kRevolutionProbesDeg),
                    [&](double deg) { return check.Confirms(Turn(axis, deg), options); });
    if (turned) result.revolution_axis = RefineAxis(check, axis, 97.0);
    AddAxialSymmetries(check, set, options, axis);
  }

  const Eigen::Vector3d c = centroid.cast<double>();
  const auto about_centroid = [&](const Eigen::Matrix3d& r) {
    Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
    t.topLeftCorner<3, 3>() = r;
    t.topRightCorner<3, 1>() = c - r * c;  // in the surface's own frame
    return t;
  };
  if (result.revolution_axis) {
    // The identity and one flip: the turns about the axis are implied by it.
    result.transforms.push_back(Eigen::Matrix4d::Identity());
    for (const Eigen::Matrix3d& r : set.found())
      if ((r * *result.revolution_axis).dot(*result.revolution_axis) < 0.0) {
        result.transforms.push_back(about_centroid(r));
        break;
      }
    return result;
  }
  set.Close();
  for (const Eigen::Matrix3d& r : set.found()) result.transforms.push_back(about_centroid(r));
  return result;
}

}  // namespace r3pm
