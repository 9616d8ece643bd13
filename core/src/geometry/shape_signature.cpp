#include "r3pm/geometry/shape_signature.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/neighbourhood.h"
#include "r3pm/geometry/preprocess.h"

namespace r3pm {
namespace {

// The radii as shares of the model's diagonal: the smallest sees edges and
// holes, the largest the walls' thickness and the part's proportions.
constexpr double kRadiusShares[] = {0.05, 0.1, 0.2};
// Neighbours come from a voxel grid of radius / kVoxelsPerRadius: about 50 of
// them in a flat disc, whatever the sampling density was.
constexpr float kVoxelsPerRadius = 4;
constexpr int kMaxNeighbours = 192;
constexpr size_t kMinNeighbours = 8;
// A scan's rung is measured only at radii of this many times its noise: below
// that the noise, not the shape, sets the surface variation.
constexpr double kNoiseRadii = 10.0;
// Scans are thinned to this many points before voxelizing (a depth frame of a
// large part close up has 10^5); statistics are taken at this many of them.
constexpr Eigen::Index kScanPoints = 16384;
constexpr Eigen::Index kScanQueries = 512;
// A rung counts for a scan with this many measured points.
constexpr int kMinMeasured = 32;
// Views: directions spread over the sphere; a sample point is seen when it is
// in front in a depth buffer of the sample and faces the view within 75 deg
// (a depth camera returns nothing beyond that), and of a seen point's
// neighbours only those facing the view count. 80 views: twice as many gained
// nothing measurable on the identification protocol and doubled the cost.
constexpr int kViews = 80;
// Points of a view whose neighbourhoods are measured, evenly strided: the
// cost of loading a model; 256 shortlisted no better than 64.
constexpr size_t kViewQueries = 64;
constexpr float kMinFacingCos = 0.26f;
constexpr Eigen::Index kMinSeen = 16;
// Percentiles of the robust spreads: flying pixels and stray returns fall outside.
constexpr double kLowPercentile = 0.02, kHighPercentile = 0.98;
// The widths' weight against the histograms' L1 distance: the widths are the
// stronger statistic (alone they shortlist about as well as both together at
// weights 2-20; the histograms settle near-ties). The floor of a width (share
// of the view's largest) keeps a flat view's thickness from being compared to
// the last tenth of a millimetre.
constexpr double kWidthWeight = 4.0;
constexpr float kWidthFloor = 0.05f;

int RungOf(double radius) {
  return static_cast<int>(std::lround(2.0 * std::log2(radius)));
}

// The neighbours of a voxel grid, with the grid's normals when it has any.
struct Grid {
  KdTree tree;
  Normals normals;  // empty: every neighbour counts
};

// sqrt(3 x surface variation) of each query's neighbourhood within `radius`,
// in [0, 1]; -1 where it has too few neighbours. With a view direction `eye`
// (from the part towards the sensor) and the grid's normals, only the
// neighbours a sensor there would return count.
std::vector<float> Variations(const Grid& grid, const Points& queries,
                              const std::optional<Eigen::Vector3f>& eye, float radius) {
  const KdTree& tree = grid.tree;
  const bool sided = eye && grid.normals.cols() > 0;
  std::vector<float> out(static_cast<size_t>(queries.cols()), -1.0f);
  for (Eigen::Index i = 0; i < queries.cols(); ++i) {
    std::vector<Neighbor> near = tree.KNearestWithin(queries.col(i), kMaxNeighbours, radius);
    if (sided)
      std::erase_if(near, [&](const Neighbor& n) {
        return grid.normals.col(n.index).dot(*eye) < kMinFacingCos;
      });
    if (near.size() < kMinNeighbours) continue;
    const Eigen::Vector3f lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(NeighbourhoodScatter(tree.points(), near),
                                                       Eigen::EigenvaluesOnly)
            .eigenvalues()
            .cwiseMax(0.0f);
    const float sum = lambda.sum();
    if (!(sum > 0)) continue;
    out[static_cast<size_t>(i)] = std::min(1.0f, std::sqrt(3.0f * lambda(0) / sum));
  }
  return out;
}

// Adds `value` in [0, 1] to `histogram` with linear weights on its two nearest
// bin centres, so that noise moving a value across a bin edge moves little mass.
void AddSoft(Eigen::Ref<Eigen::VectorXf> histogram, float value) {
  const float x = std::clamp(value * kShapeBins - 0.5f, 0.0f, kShapeBins - 1.0f);
  const int lo = static_cast<int>(std::floor(x));
  const int hi = std::min(lo + 1, kShapeBins - 1);
  const float w = x - static_cast<float>(lo);
  histogram(lo) += 1.0f - w;
  histogram(hi) += w;
}

// The kLowPercentile-kHighPercentile spread of `points` along `direction`.
float RobustSpread(const Points& points, const Eigen::Vector3f& direction) {
  std::vector<float> t(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    t[static_cast<size_t>(i)] = direction.dot(points.col(i));
  const auto at = [&](double share) {
    const auto k = static_cast<size_t>(share * static_cast<double>(t.size() - 1));
    std::nth_element(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(k), t.end());
    return t[k];
  };
  const float lo = at(kLowPercentile);
  return at(kHighPercentile) - lo;
}

Eigen::Matrix3f PrincipalAxes(const Points& points) {
  const Eigen::Vector3f mean = points.rowwise().mean();
  const Points centred = points.colwise() - mean;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(centred * centred.transpose())
      .eigenvectors();
}

// Robust spreads along the principal axes, largest first.
Eigen::Vector3f PrincipalWidths(const Points& points) {
  const Eigen::Matrix3f axes = PrincipalAxes(points);
  Eigen::Vector3f w;
  for (int a = 0; a < 3; ++a) w(a) = RobustSpread(points, axes.col(a));
  std::sort(w.data(), w.data() + 3, std::greater<float>());
  return w;
}

// Directions evenly spread over the sphere (a Fibonacci lattice).
std::vector<Eigen::Vector3f> ViewDirections() {
  std::vector<Eigen::Vector3f> out;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < kViews; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / kViews;
    const double r = std::sqrt(1.0 - z * z);
    out.emplace_back(static_cast<float>(r * std::cos(golden * i)),
                     static_cast<float>(r * std::sin(golden * i)), static_cast<float>(z));
  }
  return out;
}

// Which of `sample` a sensor far away along `eye` sees: in front in an
// orthographic depth buffer of `pixel`-sized cells (within 1.5 cells of the
// nearest depth around it) and facing it.
std::vector<Eigen::Index> Seen(const Points& sample, const Normals& normals, bool oriented,
                               const Eigen::Vector3f& eye, float pixel) {
  const Eigen::Vector3f u = eye.unitOrthogonal(), v = eye.cross(u);
  const Eigen::Index n = sample.cols();
  Eigen::ArrayXf x(n), y(n), depth(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x(i) = u.dot(sample.col(i)) / pixel;
    y(i) = v.dot(sample.col(i)) / pixel;
    depth(i) = -eye.dot(sample.col(i));
  }
  const int x0 = static_cast<int>(std::floor(x.minCoeff())) - 1;
  const int y0 = static_cast<int>(std::floor(y.minCoeff())) - 1;
  const int width = static_cast<int>(std::floor(x.maxCoeff())) - x0 + 2;
  const int height = static_cast<int>(std::floor(y.maxCoeff())) - y0 + 2;
  std::vector<float> buffer(static_cast<size_t>(width) * static_cast<size_t>(height),
                            std::numeric_limits<float>::infinity());
  const auto cell = [&](Eigen::Index i) {
    return std::pair{static_cast<int>(std::floor(x(i))) - x0,
                     static_cast<int>(std::floor(y(i))) - y0};
  };
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto [cx, cy] = cell(i);
    float& d =
        buffer[static_cast<size_t>(cy) * static_cast<size_t>(width) + static_cast<size_t>(cx)];
    d = std::min(d, depth(i));
  }
  std::vector<Eigen::Index> seen;
  for (Eigen::Index i = 0; i < n; ++i) {
    const float facing = normals.col(i).dot(eye);
    if ((oriented ? facing : std::abs(facing)) < kMinFacingCos) continue;
    const auto [cx, cy] = cell(i);
    float nearest = std::numeric_limits<float>::infinity();
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int px = cx + dx, py = cy + dy;
        if (px < 0 || py < 0 || px >= width || py >= height) continue;
        nearest = std::min(
            nearest,
            buffer[static_cast<size_t>(py) * static_cast<size_t>(width) + static_cast<size_t>(px)]);
      }
    if (depth(i) <= nearest + 1.5f * pixel) seen.push_back(i);
  }
  return seen;
}

float MedianSpacing(const Points& points) {
  const KdTree tree(points);
  const Eigen::Index stride = std::max<Eigen::Index>(1, points.cols() / 256);
  std::vector<float> spacing;
  for (Eigen::Index i = 0; i < points.cols(); i += stride)
    spacing.push_back(std::sqrt(tree.KNearest(points.col(i), 2).back().squared_distance));
  std::nth_element(spacing.begin(),
                   spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                   spacing.end());
  return spacing[spacing.size() / 2];
}

Grid VoxelGrid(const PointCloud& cloud, float radius) {
  PointCloud voxels = VoxelDownsample(cloud, radius / kVoxelsPerRadius);
  return {KdTree(std::move(voxels.points)), std::move(voxels.normals)};
}

// The median distance of a point from the plane of its 12 nearest, over up
// to 128 evenly strided points.
float Noise(const KdTree& tree) {
  constexpr int kNeighbours = 12;
  if (tree.size() <= kNeighbours) return 0;
  const Eigen::Index stride = std::max<Eigen::Index>(1, tree.size() / 128);
  std::vector<float> sigma;
  for (Eigen::Index i = 0; i < tree.size(); i += stride) {
    const std::vector<Neighbor> near = tree.KNearest(tree.points().col(i), kNeighbours);
    const float lambda = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(
                             NeighbourhoodScatter(tree.points(), near), Eigen::EigenvaluesOnly)
                             .eigenvalues()(0);
    sigma.push_back(std::sqrt(std::max(lambda, 0.0f) / kNeighbours));
  }
  std::nth_element(sigma.begin(), sigma.begin() + static_cast<std::ptrdiff_t>(sigma.size() / 2),
                   sigma.end());
  return sigma[sigma.size() / 2];
}

}  // namespace

double ShapeRungRadius(int rung) {
  return std::exp2(0.5 * rung);
}

ShapeSignature ComputeShapeSignature(const PointCloud& surface, const Points& sample,
                                     const Normals& normals, bool oriented, float diagonal) {
  ShapeSignature signature;
  if (surface.size() < 64 || sample.cols() < 64 || normals.cols() != sample.cols() ||
      !(diagonal > 0))
    return signature;
  for (const double share : kRadiusShares) {
    const int rung = RungOf(share * diagonal);
    if (signature.rungs.empty() || signature.rungs.back() != rung) signature.rungs.push_back(rung);
  }
  const auto levels = static_cast<Eigen::Index>(signature.rungs.size());
  // What a sensor along a view returns of a neighbourhood: the surface facing
  // it. Told apart only with outward normals (else every neighbour counts).
  PointCloud grid_cloud;
  grid_cloud.points = surface.points;
  if (oriented && surface.has_normals()) grid_cloud.normals = surface.normals;
  std::vector<Grid> grids;
  for (const int rung : signature.rungs)
    grids.push_back(VoxelGrid(grid_cloud, static_cast<float>(ShapeRungRadius(rung))));
  const float pixel = 2.0f * MedianSpacing(sample);
  std::vector<Eigen::VectorXf> histograms;
  std::vector<Eigen::Vector3f> widths;
  for (const Eigen::Vector3f& eye : ViewDirections()) {
    const std::vector<Eigen::Index> seen = Seen(sample, normals, oriented, eye, pixel);
    if (static_cast<Eigen::Index>(seen.size()) < kMinSeen) continue;
    Points points(3, static_cast<Eigen::Index>(seen.size()));
    for (size_t k = 0; k < seen.size(); ++k)
      points.col(static_cast<Eigen::Index>(k)) = sample.col(seen[k]);
    const size_t stride = std::max<size_t>(1, seen.size() / kViewQueries);
    Points queries(3, static_cast<Eigen::Index>((seen.size() + stride - 1) / stride));
    for (Eigen::Index k = 0; k < queries.cols(); ++k)
      queries.col(k) = points.col(k * static_cast<Eigen::Index>(stride));
    Eigen::VectorXf h = Eigen::VectorXf::Zero(levels * kShapeBins);
    for (Eigen::Index level = 0; level < levels; ++level) {
      auto block = h.segment(level * kShapeBins, kShapeBins);
      const auto radius = static_cast<float>(ShapeRungRadius(signature.rungs[level]));
      for (const float t : Variations(grids[static_cast<size_t>(level)], queries, eye, radius))
        if (t >= 0) AddSoft(block, t);
      const float sum = block.sum();
      if (sum > 0) block /= sum;
    }
    histograms.push_back(h);
    widths.push_back(PrincipalWidths(points));
  }
  signature.histograms.resize(levels * kShapeBins, static_cast<Eigen::Index>(histograms.size()));
  signature.widths.resize(3, static_cast<Eigen::Index>(widths.size()));
  for (size_t v = 0; v < histograms.size(); ++v) {
    signature.histograms.col(static_cast<Eigen::Index>(v)) = histograms[v];
    signature.widths.col(static_cast<Eigen::Index>(v)) = widths[v];
  }
  return signature;
}

ScanShape::ScanShape(const Points& scan, const std::vector<int>& rungs, uint64_t seed) {
  if (scan.cols() < 2) return;
  PointCloud cloud;
  cloud.points = scan;
  const PointCloud thinned_cloud = Subsample(cloud, kScanPoints, SubsampleMethod::kRandom, seed);
  const Points& thinned = thinned_cloud.points;
  // The extent: the principal axes and 13 fixed directions (axes, face and body
  // diagonals of a cube); every spread is at most the scan's diameter.
  const Eigen::Matrix3f axes = PrincipalAxes(thinned);
  std::vector<Eigen::Vector3f> directions{axes.col(0), axes.col(1), axes.col(2)};
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = 0; z <= 1; ++z) {
        const Eigen::Vector3f d(static_cast<float>(x), static_cast<float>(y),
                                static_cast<float>(z));
        // One of each pair of opposite directions.
        if (z == 1 || y == 1 || (y == 0 && x == 1)) directions.push_back(d.normalized());
      }
  for (const Eigen::Vector3f& d : directions) extent_ = std::max(extent_, RobustSpread(thinned, d));
  widths_ = PrincipalWidths(thinned);

  std::vector<int> unique = rungs;
  std::sort(unique.begin(), unique.end());
  unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
  if (unique.empty()) return;
  const float noise = Noise(KdTree(thinned));
  for (const int rung : unique) {
    Rung level{.rung = rung, .histogram = Eigen::VectorXf::Zero(kShapeBins)};
    const auto radius = static_cast<float>(ShapeRungRadius(rung));
    if (radius < kNoiseRadii * noise) {
      rungs_.push_back(std::move(level));
      continue;
    }
    const Grid grid = VoxelGrid(thinned_cloud, radius);
    const KdTree& tree = grid.tree;
    const Eigen::Index stride = std::max<Eigen::Index>(1, tree.size() / kScanQueries);
    Points queries(3, (tree.size() + stride - 1) / stride);
    for (Eigen::Index i = 0; i < queries.cols(); ++i)
      queries.col(i) = tree.points().col(i * stride);
    int measured = 0;
    for (const float t : Variations(grid, queries, std::nullopt, radius))
      if (t >= 0) AddSoft(level.histogram, t), ++measured;
    level.measured = measured >= kMinMeasured;
    if (level.measured) level.histogram /= level.histogram.sum();
    rungs_.push_back(std::move(level));
  }
}

double ScanShape::Distance(const ShapeSignature& model) const {
  // The model's rungs the scan measured, as (model level, scan level).
  std::vector<std::pair<Eigen::Index, size_t>> common;
  for (size_t level = 0; level < model.rungs.size(); ++level)
    for (size_t s = 0; s < rungs_.size(); ++s)
      if (rungs_[s].rung == model.rungs[level] && rungs_[s].measured)
        common.emplace_back(static_cast<Eigen::Index>(level), s);
  if (common.empty() || model.empty()) return std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < model.histograms.cols(); ++v) {
    double histogram = 0;
    for (const auto& [level, s] : common)
      histogram +=
          (model.histograms.col(v).segment(level * kShapeBins, kShapeBins) - rungs_[s].histogram)
              .cwiseAbs()
              .sum();
    histogram /= static_cast<double>(common.size());
    const Eigen::Vector3f view = model.widths.col(v);
    const float floor = kWidthFloor * view(0);
    double widths = 0;
    for (int a = 0; a < 3; ++a)
      widths += std::abs(std::log((widths_(a) + floor) / (view(a) + floor)));
    best = std::min(best, histogram + kWidthWeight * widths / 3.0);
  }
  return best;
}

}  // namespace r3pm
