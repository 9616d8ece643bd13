#include "r3pm/geometry/point_pair_votes.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <queue>

#include "r3pm/common/error.h"
#include "r3pm/geometry/neighbourhood.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kTwoPi = 2 * kPi;

// The rotation that takes the unit vector n onto +x (the reference frame of a
// point pair, before the turn about x).
Eigen::Matrix3f ToXAxis(const Eigen::Vector3f& n) {
  return Eigen::Quaternionf::FromTwoVectors(n, Eigen::Vector3f::UnitX()).toRotationMatrix();
}

// The turn about x that brings `v` (already in the reference frame) into the
// half-plane z = 0, y > 0, with its sign: turning by -Turn(v) does it.
float Turn(const Eigen::Vector3f& v) {
  return std::atan2(v.z(), v.y());
}

float Angle(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

void RequireFinite(const Eigen::Matrix3Xf& m, const char* what) {
  if (!m.allFinite())
    throw Error(ErrorCode::kInvalidArgument, std::string("point pairs: ") + what + " not finite");
}

// Degrees between two rotations.
double DegreesApart(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
  const double c =
      std::clamp((static_cast<double>((a.transpose() * b).trace()) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

}  // namespace

PointPairModel::PointPairModel(const Points& points, const Normals& normals,
                               const PointPairSettings& settings)
    : settings_(settings) {
  if (normals.cols() != points.cols())
    throw Error(ErrorCode::kInvalidArgument, "point pairs: points and normals differ in number");
  if (points.cols() < 8)
    throw Error(ErrorCode::kInvalidArgument, "point pairs: a part needs at least 8 points");
  if (settings.model_points < 8 || settings.distance_step <= 0 || settings.distance_step > 1 ||
      settings.angle_bins < 2 || settings.turn_bins < 4 || settings.max_pairs_per_feature < 1)
    throw Error(ErrorCode::kInvalidArgument, "point pairs: settings out of range");
  RequireFinite(points, "part points");
  RequireFinite(normals, "part normals");

  const std::vector<Eigen::Index> picked =
      FarthestPointIndices(points, settings.model_points, settings.seed);
  points_.resize(3, static_cast<Eigen::Index>(picked.size()));
  normals_.resize(3, points_.cols());
  for (size_t i = 0; i < picked.size(); ++i) {
    points_.col(static_cast<Eigen::Index>(i)) = points.col(picked[i]);
    normals_.col(static_cast<Eigen::Index>(i)) = normals.col(picked[i]).normalized();
  }
  RequireFinite(normals_, "part normals (zero length)");
  const Eigen::Vector3f lo = points_.rowwise().minCoeff(), hi = points_.rowwise().maxCoeff();
  const float diameter = (hi - lo).norm();
  if (!(diameter > 0))
    throw Error(ErrorCode::kInvalidArgument, "point pairs: the part's points are all one point");
  step_ = static_cast<float>(settings.distance_step) * diameter;
  distance_bins_ = static_cast<int>(std::ceil(diameter / step_)) + 1;

  const Eigen::Index m = points_.cols();
  frames_.resize(static_cast<size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i) frames_[static_cast<size_t>(i)] = ToXAxis(normals_.col(i));

  // Two passes over every ordered pair: count per key, then fill (CSR). A
  // feature that many pairs share (two points on one plane face) says little
  // about the pose and would cost most of the voting: it keeps an even subset.
  const size_t keys = static_cast<size_t>(distance_bins_) * settings.angle_bins *
                      settings.angle_bins * settings.angle_bins;
  std::vector<uint32_t> count(keys, 0);
  std::vector<int> key_of(static_cast<size_t>(m * m), -1);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < m; ++j) {
      if (i == j) continue;
      const int key = Key(points_.col(i), normals_.col(i), points_.col(j), normals_.col(j));
      key_of[static_cast<size_t>(i * m + j)] = key;
      if (key >= 0) ++count[static_cast<size_t>(key)];
    }
  const auto cap = static_cast<uint32_t>(settings.max_pairs_per_feature);
  std::vector<uint32_t> stride(keys, 1);
  offsets_.assign(keys + 1, 0);
  for (size_t k = 0; k < keys; ++k) {
    stride[k] = std::max<uint32_t>(1, (count[k] + cap - 1) / cap);
    offsets_[k + 1] = offsets_[k] + (count[k] + stride[k] - 1) / stride[k];
  }
  entries_.resize(offsets_.back());
  std::vector<uint32_t> seen(keys, 0);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < m; ++j) {
      const int key = key_of[static_cast<size_t>(i * m + j)];
      if (key < 0) continue;
      const auto k = static_cast<size_t>(key);
      if (seen[k]++ % stride[k] != 0) continue;
      const Eigen::Vector3f v = frames_[static_cast<size_t>(i)] * (points_.col(j) - points_.col(i));
      entries_[offsets_[k] + (seen[k] - 1) / stride[k]] = {static_cast<uint32_t>(i), Turn(v)};
    }
}

int PointPairModel::Key(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                        const Eigen::Vector3f& q, const Eigen::Vector3f& m) const {
  const Eigen::Vector3f d = q - p;
  const float distance = d.norm();
  if (!(distance > 0)) return -1;
  const int db = static_cast<int>(distance / step_);
  if (db >= distance_bins_) return -1;
  const int bins = settings_.angle_bins;
  const auto bin = [&](float angle) {
    return std::min(bins - 1, static_cast<int>(angle / kPi * static_cast<float>(bins)));
  };
  return ((db * bins + bin(Angle(n, d))) * bins + bin(Angle(m, d))) * bins + bin(Angle(n, m));
}

std::vector<PoseVote> PointPairModel::Vote(const Points& scene, const Normals& scene_normals,
                                           const PointPairVoteOptions& options) const {
  if (empty() || scene.cols() < 8) return {};
  if (scene_normals.cols() != scene.cols())
    throw Error(ErrorCode::kInvalidArgument,
                "point pairs: scan points and normals differ in number");
  const Points& sp = scene;
  const Normals& sn = scene_normals;
  const Eigen::Index s = scene.cols();
  const Eigen::Index references = std::min(options.reference_points, s);
  const int turns = settings_.turn_bins;
  const float per_turn = static_cast<float>(turns) / kTwoPi;
  const auto m = static_cast<size_t>(points_.cols());
  std::vector<float> accumulator(m * static_cast<size_t>(turns));

  struct Peak {
    Eigen::Matrix4f pose;
    float votes;
  };
  std::vector<Peak> peaks;
  for (Eigen::Index r = 0; r < references; ++r) {
    const Eigen::Vector3f p = sp.col(r), n = sn.col(r);
    if (!n.allFinite() || n.squaredNorm() < 0.5f) continue;
    const Eigen::Matrix3f frame = ToXAxis(n);
    std::fill(accumulator.begin(), accumulator.end(), 0.0f);
    for (Eigen::Index j = 0; j < s; ++j) {
      if (j == r) continue;
      const int key = Key(p, n, sp.col(j), sn.col(j));
      if (key < 0) continue;
      const float scene_turn = Turn(frame * (sp.col(j) - p));
      for (uint32_t e = offsets_[static_cast<size_t>(key)];
           e < offsets_[static_cast<size_t>(key) + 1]; ++e) {
        float turn = entries_[e].turn - scene_turn;
        if (turn < 0) turn += kTwoPi;
        if (turn >= kTwoPi) turn -= kTwoPi;
        const int bin = std::min(turns - 1, static_cast<int>(turn * per_turn));
        accumulator[entries_[e].point * static_cast<size_t>(turns) + static_cast<size_t>(bin)] += 1;
      }
    }
    const auto top = std::max_element(accumulator.begin(), accumulator.end());
    if (*top < 1) continue;
    const auto cell = static_cast<size_t>(top - accumulator.begin());
    const size_t i = cell / static_cast<size_t>(turns);
    const float turn = (static_cast<float>(cell % static_cast<size_t>(turns)) + 0.5f) / per_turn;
    // scene -> part: the part point's frame, undone after the turn, after the scene point's frame.
    const Eigen::Matrix3f rotation =
        frames_[i].transpose() *
        Eigen::AngleAxisf(turn, Eigen::Vector3f::UnitX()).toRotationMatrix() * frame;
    Peak peak{Eigen::Matrix4f::Identity(), *top};
    peak.pose.topLeftCorner<3, 3>() = rotation;
    peak.pose.topRightCorner<3, 1>() = points_.col(static_cast<Eigen::Index>(i)) - rotation * p;
    peaks.push_back(peak);
  }

  // Greedy clustering, strongest peak first; a cluster's pose is the
  // vote-weighted mean of its members' (each alone is off by up to the
  // sample spacing, as its reference point matched the nearest part point).
  std::vector<size_t> order(peaks.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return peaks[a].votes > peaks[b].votes; });
  const float near = static_cast<float>(options.cluster_distance) * step_;
  const Eigen::Vector3f centre = sp.rowwise().mean();
  struct Cluster {
    Eigen::Matrix4f first;
    Eigen::Vector4f quaternion = Eigen::Vector4f::Zero();   // weighted sum, signs aligned
    Eigen::Vector3f translation = Eigen::Vector3f::Zero();  // weighted sum
    float votes = 0;
  };
  std::vector<Cluster> clusters;
  const auto placed = [&](const Eigen::Matrix4f& pose) -> Eigen::Vector3f {
    return pose.topLeftCorner<3, 3>() * centre + pose.topRightCorner<3, 1>();
  };
  for (const size_t k : order) {
    const Eigen::Matrix4f& pose = peaks[k].pose;
    Cluster* home = nullptr;
    for (Cluster& c : clusters)
      if ((placed(pose) - placed(c.first)).norm() <= near &&
          DegreesApart(pose.topLeftCorner<3, 3>(), c.first.topLeftCorner<3, 3>()) <=
              options.cluster_deg) {
        home = &c;
        break;
      }
    if (home == nullptr) {
      clusters.push_back({pose});
      home = &clusters.back();
    }
    Eigen::Vector4f q = Eigen::Quaternionf(Eigen::Matrix3f(pose.topLeftCorner<3, 3>())).coeffs();
    if (home->votes > 0 && q.dot(home->quaternion) < 0) q = -q;
    home->quaternion += peaks[k].votes * q;
    home->translation += peaks[k].votes * pose.topRightCorner<3, 1>();
    home->votes += peaks[k].votes;
  }
  std::vector<PoseVote> poses;
  for (const Cluster& c : clusters) {
    PoseVote vote{Eigen::Matrix4f::Identity(), c.votes};
    vote.pose.topLeftCorner<3, 3>() =
        Eigen::Quaternionf(c.quaternion.normalized()).toRotationMatrix();
    vote.pose.topRightCorner<3, 1>() = c.translation / c.votes;
    poses.push_back(vote);
  }
  std::stable_sort(poses.begin(), poses.end(),
                   [](const PoseVote& a, const PoseVote& b) { return a.votes > b.votes; });
  if (poses.size() > static_cast<size_t>(std::max(0, options.max_poses)))
    poses.resize(static_cast<size_t>(std::max(0, options.max_poses)));
  return poses;
}

Normals NormalsFacing(const KdTree& cloud, const Points& at, const Eigen::Vector3f& viewpoint,
                      bool away, int neighbours) {
  Normals normals = Normals::Zero(3, at.cols());
  if (cloud.size() < 3) return normals;
  for (Eigen::Index i = 0; i < at.cols(); ++i) {
    const Eigen::Matrix3f scatter =
        NeighbourhoodScatter(cloud.points(), cloud.KNearest(at.col(i), neighbours));
    Eigen::Vector3f n =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(scatter).eigenvectors().col(0);
    const bool facing = n.dot(viewpoint - at.col(i)) > 0;
    if (facing == away) n = -n;
    normals.col(i) = n;
  }
  return normals;
}

Normals ConsistentNormals(const KdTree& cloud, const Points& at, int neighbours) {
  const Eigen::Vector3f centroid =
      at.cols() > 0 ? Eigen::Vector3f(at.rowwise().mean()) : Eigen::Vector3f::Zero();
  Normals normals = NormalsFacing(cloud, at, centroid, true, neighbours);
  const Eigen::Index n = at.cols();
  if (n < 2) return normals;
  constexpr int kGraphNeighbours = 8;
  const KdTree graph(at);
  std::vector<char> done(static_cast<size_t>(n), 0);
  // Prim's tree grown by the flattest turn between neighbours (1 - |cos|):
  // the sign is handed on where the surface bends least.
  using Edge = std::pair<float, std::pair<Eigen::Index, Eigen::Index>>;  // cost, (from, to)
  std::vector<Eigen::Index> by_reach(static_cast<size_t>(n));
  std::iota(by_reach.begin(), by_reach.end(), Eigen::Index{0});
  std::stable_sort(by_reach.begin(), by_reach.end(), [&](Eigen::Index a, Eigen::Index b) {
    return (at.col(a) - centroid).squaredNorm() > (at.col(b) - centroid).squaredNorm();
  });
  for (const Eigen::Index seed : by_reach) {
    if (done[static_cast<size_t>(seed)]) continue;
    done[static_cast<size_t>(seed)] = 1;  // its fitted normal already points away
    std::priority_queue<Edge, std::vector<Edge>, std::greater<>> frontier;
    const auto push = [&](Eigen::Index from) {
      for (const Neighbor& near : graph.KNearest(at.col(from), kGraphNeighbours + 1))
        if (!done[static_cast<size_t>(near.index)])
          frontier.push(
              {1 - std::abs(normals.col(from).dot(normals.col(near.index))), {from, near.index}});
    };
    push(seed);
    while (!frontier.empty()) {
      const auto [from, to] = frontier.top().second;
      frontier.pop();
      if (done[static_cast<size_t>(to)]) continue;
      done[static_cast<size_t>(to)] = 1;
      if (normals.col(to).dot(normals.col(from)) < 0) normals.col(to) = -normals.col(to);
      push(to);
    }
  }
  return normals;
}

}  // namespace r3pm
