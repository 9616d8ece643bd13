#include "r3pm/net/local_context.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/net/architecture.h"
#include "tensor_access.h"

namespace r3pm {
namespace {

// Candidates fetched per point before the radius cut: enough that a CAD sample
// a few times denser than the scan still fills most of its ball.
constexpr int kCandidatesPerNeighbor = 6;
// Points per block of the MLP: its activations (width x block * k) stay in cache.
constexpr Eigen::Index kBlockPoints = 32;

struct Surface {
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // zero when the ball is degenerate
  float curvature = 0.0f;                            // lambda_min / trace
};

Surface FitSurface(const Points& points, const std::vector<Neighbor>& ball) {
  Surface s;
  if (ball.size() < 3) return s;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Neighbor& nb : ball) mean += points.col(nb.index).cast<double>();
  mean /= static_cast<double>(ball.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Neighbor& nb : ball) {
    const Eigen::Vector3d d = points.col(nb.index).cast<double>() - mean;
    cov += d * d.transpose();
  }
  const double trace = cov.trace();
  if (!(trace > 0.0)) return s;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(cov);  // ascending eigenvalues
  s.normal = eigen.eigenvectors().col(0).cast<float>();
  s.curvature = static_cast<float>(std::max(0.0, eigen.eigenvalues()(0)) / trace);
  return s;
}

void CheckInputs(const Points& points, int neighbors, float radius) {
  if (points.cols() == 0)
    throw Error(ErrorCode::kInvalidArgument, "local context: the cloud is empty");
  if (!points.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "local context: the cloud has non-finite coordinates");
  if (neighbors < 1)
    throw Error(ErrorCode::kInvalidArgument,
                "local context: neighbors must be at least 1, got " + std::to_string(neighbors));
  if (!(radius > 0.0f) || !std::isfinite(radius))
    throw Error(ErrorCode::kInvalidArgument,
                "local context: radius must be positive and finite, got " + std::to_string(radius));
}

}  // namespace

Eigen::MatrixXf LocalPairFeatures(const Points& points, int neighbors, float radius, int threads) {
  CheckInputs(points, neighbors, radius);
  const Eigen::Index n = points.cols();
  const KdTree tree(points);
  std::vector<std::vector<Neighbor>> balls(static_cast<size_t>(n));
  std::vector<Surface> surfaces(static_cast<size_t>(n));
  ParallelFor(n, threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t c = begin; c < end; ++c) {
      std::vector<Neighbor> ball =
          tree.KNearestWithin(points.col(c), kCandidatesPerNeighbor * neighbors, radius);
      // The query point is its own nearest neighbour; with duplicates it may sort
      // after one, so put it first explicitly.
      const auto self =
          std::find_if(ball.begin(), ball.end(), [&](const Neighbor& nb) { return nb.index == c; });
      if (self == ball.end())
        ball.insert(ball.begin(), Neighbor{c, 0.0f});
      else
        std::rotate(ball.begin(), self, self + 1);
      surfaces[static_cast<size_t>(c)] = FitSurface(points, ball);
      balls[static_cast<size_t>(c)] = std::move(ball);
    }
  });

  Eigen::MatrixXf features(kLocalPairInputs, n * neighbors);
  ParallelFor(n, threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t c = begin; c < end; ++c) {
      const std::vector<Neighbor>& ball = balls[static_cast<size_t>(c)];
      const auto count = static_cast<Eigen::Index>(ball.size());
      const Surface& sc = surfaces[static_cast<size_t>(c)];
      for (int i = 0; i < neighbors; ++i) {
        // Spread over the ball by rank; a small ball repeats its points.
        const Eigen::Index rank =
            count >= neighbors
                ? (neighbors == 1 ? 0
                                  : (static_cast<Eigen::Index>(i) * (count - 1)) / (neighbors - 1))
                : i % count;
        const Eigen::Index j = ball[static_cast<size_t>(rank)].index;
        const Surface& sj = surfaces[static_cast<size_t>(j)];
        const Eigen::Vector3f d = points.col(j) - points.col(c);
        const float length = d.norm();
        const Eigen::Vector3f dir =
            length > 0.0f ? Eigen::Vector3f(d / length) : Eigen::Vector3f::Zero();
        auto f = features.col(c * neighbors + i);
        f(0) = length / radius;
        f(1) = std::abs(sc.normal.dot(dir));
        f(2) = std::abs(sj.normal.dot(dir));
        f(3) = std::abs(sc.normal.dot(sj.normal));
        f(4) = sj.curvature;
      }
    }
  });
  return features;
}

LocalContextNet LocalContextNetFromWeights(const Weights& weights) {
  LocalContextNet net;
  const Architecture& a = weights.architecture;
  if (!a.has_local_context()) return net;
  net.neighbors = a.local_neighbors;
  net.radius = static_cast<float>(a.local_radius);
  for (size_t i = 0; i + 1 < a.local_widths.size(); ++i)
    net.layers.push_back(LinearFromWeights(weights, "local." + std::to_string(i)));
  return net;
}

void LocalContextFeatures(const LocalContextNet& net, const Points& points, int threads,
                          Eigen::Ref<Eigen::MatrixXf> out) {
  const Eigen::Index n = points.cols(), k = net.neighbors;
  if (net.layers.empty() || out.rows() != net.dim() || out.cols() != n)
    throw Error(ErrorCode::kInternal, "local context: output is not D_local x N");
  const Eigen::MatrixXf pairs = LocalPairFeatures(points, net.neighbors, net.radius, threads);
  const Eigen::Index blocks = (n + kBlockPoints - 1) / kBlockPoints;
  ParallelFor(blocks, threads, [&](std::ptrdiff_t first, std::ptrdiff_t last) {
    Eigen::MatrixXf ping, pong;
    for (std::ptrdiff_t b = first; b < last; ++b) {
      const Eigen::Index begin = b * kBlockPoints, count = std::min(kBlockPoints, n - begin);
      const Eigen::Index cols = count * k;
      const Eigen::MatrixXf* in = nullptr;
      for (size_t l = 0; l < net.layers.size(); ++l) {
        Eigen::MatrixXf& dst = l % 2 == 0 ? ping : pong;
        dst.resize(net.layers[l].out(), cols);
        if (l == 0)
          ApplyLinear(net.layers[l], pairs.middleCols(begin * k, cols), dst, /*relu=*/true, 1);
        else
          ApplyLinear(net.layers[l], *in, dst, /*relu=*/true, 1);
        in = &dst;
      }
      for (Eigen::Index p = 0; p < count; ++p)
        out.col(begin + p) = in->middleCols(p * k, k).rowwise().maxCoeff();
    }
  });
}

}  // namespace r3pm
