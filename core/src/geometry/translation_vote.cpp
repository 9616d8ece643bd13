#include "r3pm/geometry/translation_vote.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm {
namespace {

void Check(const Points& source, const Points& target, const TranslationVoteOptions& o) {
  const auto fail = [](const std::string& what) {
    throw Error(ErrorCode::kInvalidArgument, "translation vote: " + what);
  };
  if (source.cols() == 0 || target.cols() == 0) fail("a cloud is empty");
  if (!source.allFinite() || !target.allFinite()) fail("a cloud has a non-finite coordinate");
  if (!(std::isfinite(o.cell) && o.cell > 0))
    fail("cell must be > 0, got " + std::to_string(o.cell));
  if (o.max_peaks < 1) fail("max_peaks must be >= 1, got " + std::to_string(o.max_peaks));
  // Three cells keep the peaks' 3x3x3 blocks apart, which the refinement relies on.
  if (o.min_separation < 3)
    fail("min_separation must be >= 3, got " + std::to_string(o.min_separation));
  if (o.max_source < 1 || o.max_target < 1) fail("max_source and max_target must be >= 1");
  if (o.max_cells < 27) fail("max_cells must be >= 27, got " + std::to_string(o.max_cells));
}

// The vote space: a box of cells covering every pairwise difference.
struct Grid {
  Eigen::Vector3f origin;
  float cell = 0;
  std::array<Eigen::Index, 3> dims{};

  Eigen::Index Size() const { return dims[0] * dims[1] * dims[2]; }
  Eigen::Index Index(const Eigen::Vector3i& c) const {
    return (c(2) * dims[1] + c(1)) * dims[0] + c(0);
  }
  Eigen::Vector3i Coordinates(Eigen::Index i) const {
    return {static_cast<int>(i % dims[0]), static_cast<int>((i / dims[0]) % dims[1]),
            static_cast<int>(i / (dims[0] * dims[1]))};
  }
};

Grid MakeGrid(const Points& source, const Points& target, const TranslationVoteOptions& o) {
  Grid g;
  g.origin = target.rowwise().minCoeff() - source.rowwise().maxCoeff();
  const Eigen::Vector3f extent =
      target.rowwise().maxCoeff() - source.rowwise().minCoeff() - g.origin;
  if (!g.origin.allFinite() || !extent.allFinite())
    throw Error(ErrorCode::kInvalidArgument,
                "translation vote: the clouds' differences exceed the float range");
  g.cell = static_cast<float>(o.cell);
  // Counted in double: a far outlier must coarsen the vote, not overflow it.
  const auto cells = [&](int a) { return std::floor(static_cast<double>(extent(a)) / g.cell) + 1; };
  while (cells(0) * cells(1) * cells(2) > static_cast<double>(o.max_cells))
    g.cell *= 1.25f;  // a coarser vote rather than an unbounded allocation
  for (int a = 0; a < 3; ++a) g.dims[static_cast<size_t>(a)] = static_cast<Eigen::Index>(cells(a));
  return g;
}

// The low corner of the 3x3x3 block around cell `c`.
Eigen::Vector3f BlockOrigin(const Grid& g, const Eigen::Vector3i& c) {
  return g.origin + ((c.array() - 1).cast<float>() * g.cell).matrix();
}

// A peak's position within its block, by a second vote at a quarter of the
// cell over the differences that fell in the block: the fullest 3x3x3 block of
// the finer grid, at the mean of its differences. A face's votes form a sheet
// through the true translation and the faces' sheets cross there, so the finer
// vote peaks at the crossing; a plain mean over the coarse block would be
// pulled along the sheets by how the overlap of a partial view falls off.
Eigen::Vector3f RefinePeak(const std::vector<Eigen::Vector3f>& differences,
                           const Eigen::Vector3f& block_origin, float cell) {
  constexpr int kSub = 4, kSide = 3 * kSub;  // the coarse block is 3 cells wide
  const float fine = cell / kSub;
  std::array<uint32_t, kSide * kSide * kSide> bins{};
  const auto bin_of = [&](const Eigen::Vector3f& d) {
    Eigen::Vector3i b;
    for (int a = 0; a < 3; ++a)
      b(a) = std::clamp(static_cast<int>((d(a) - block_origin(a)) / fine), 0, kSide - 1);
    return b;
  };
  const auto index = [](int x, int y, int z) {
    return static_cast<size_t>((z * kSide + y) * kSide + x);
  };
  for (const Eigen::Vector3f& d : differences) {
    const Eigen::Vector3i b = bin_of(d);
    ++bins[index(b(0), b(1), b(2))];
  }
  Eigen::Vector3i best(kSide / 2, kSide / 2, kSide / 2);
  uint64_t best_sum = 0;
  for (int z = 1; z < kSide - 1; ++z)
    for (int y = 1; y < kSide - 1; ++y)
      for (int x = 1; x < kSide - 1; ++x) {
        uint64_t sum = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) sum += bins[index(x + dx, y + dy, z + dz)];
        if (sum > best_sum) best_sum = sum, best = {x, y, z};
      }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  size_t count = 0;
  for (const Eigen::Vector3f& d : differences)
    if ((bin_of(d) - best).cwiseAbs().maxCoeff() <= 1) mean += d.cast<double>(), ++count;
  if (count == 0) return block_origin + Eigen::Vector3f::Constant(1.5f * cell);
  return (mean / static_cast<double>(count)).cast<float>();
}

int Chebyshev(const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

}  // namespace

std::vector<TranslationPeak> VoteTranslations(const Points& source_in, const Points& target_in,
                                              const TranslationVoteOptions& options) {
  Check(source_in, target_in, options);
  const Points source = EvenlySpacedColumns(source_in, options.max_source);
  const Points target = EvenlySpacedColumns(target_in, options.max_target);
  const Grid grid = MakeGrid(source, target, options);

  // Both clouds in cell units, the source also shifted by the grid's origin, so
  // a pair's cell is the integer part of a difference.
  const Eigen::Array3Xf target_cells = target.array() / grid.cell;
  const Eigen::Array3Xf source_cells = (source.colwise() + grid.origin).array() / grid.cell;
  const auto cell_of = [&](Eigen::Index i, Eigen::Index j) {
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a)
      c(a) = std::clamp(static_cast<int>(target_cells(a, j) - source_cells(a, i)), 0,
                        static_cast<int>(grid.dims[static_cast<size_t>(a)]) - 1);
    return c;
  };
  std::vector<uint32_t> votes(static_cast<size_t>(grid.Size()), 0);
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    for (Eigen::Index j = 0; j < target.cols(); ++j)
      ++votes[static_cast<size_t>(grid.Index(cell_of(i, j)))];

  // A peak is judged by its 3x3x3 block, so a translation on a cell border is
  // not split in two; only the fullest single cells are candidates.
  const auto each_in_block = [&](const Eigen::Vector3i& c, const auto& visit) {
    for (int z = std::max(0, c(2) - 1);
         z <= std::min<int>(static_cast<int>(grid.dims[2]) - 1, c(2) + 1); ++z)
      for (int y = std::max(0, c(1) - 1);
           y <= std::min<int>(static_cast<int>(grid.dims[1]) - 1, c(1) + 1); ++y)
        for (int x = std::max(0, c(0) - 1);
             x <= std::min<int>(static_cast<int>(grid.dims[0]) - 1, c(0) + 1); ++x)
          visit(static_cast<size_t>(grid.Index({x, y, z})));
  };
  std::vector<Eigen::Index> candidates;
  for (Eigen::Index i = 0; i < grid.Size(); ++i)
    if (votes[static_cast<size_t>(i)] > 0) candidates.push_back(i);
  const size_t keep = std::min(candidates.size(), static_cast<size_t>(32 * options.max_peaks));
  const auto fuller = [&](Eigen::Index a, Eigen::Index b) {
    return votes[static_cast<size_t>(a)] != votes[static_cast<size_t>(b)]
               ? votes[static_cast<size_t>(a)] > votes[static_cast<size_t>(b)]
               : a < b;
  };
  std::nth_element(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep),
                   candidates.end(), fuller);
  candidates.resize(keep);
  std::vector<std::pair<uint64_t, Eigen::Index>> scored;
  for (Eigen::Index c : candidates) {
    uint64_t sum = 0;
    each_in_block(grid.Coordinates(c), [&](size_t k) { sum += votes[k]; });
    scored.emplace_back(sum, c);
  }
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });

  std::vector<Eigen::Vector3i> chosen;
  std::vector<uint64_t> chosen_votes;
  for (const auto& [sum, index] : scored) {
    if (chosen.size() == static_cast<size_t>(options.max_peaks)) break;
    const Eigen::Vector3i c = grid.Coordinates(index);
    const bool apart = std::all_of(chosen.begin(), chosen.end(), [&](const Eigen::Vector3i& p) {
      return Chebyshev(p, c) >= options.min_separation;
    });
    if (apart) chosen.push_back(c), chosen_votes.push_back(sum);
  }

  // Each peak refined from the differences that voted in its block. The blocks
  // do not overlap (min_separation >= 3), so the vote grid, cleared, labels each
  // cell with its peak.
  std::fill(votes.begin(), votes.end(), 0);
  for (size_t p = 0; p < chosen.size(); ++p)
    each_in_block(chosen[p], [&](size_t k) { votes[k] = static_cast<uint32_t>(p + 1); });
  std::vector<std::vector<Eigen::Vector3f>> differences(chosen.size());
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    for (Eigen::Index j = 0; j < target.cols(); ++j)
      if (const uint32_t label = votes[static_cast<size_t>(grid.Index(cell_of(i, j)))])
        differences[label - 1].push_back(target.col(j) - source.col(i));
  std::vector<TranslationPeak> peaks;
  for (size_t p = 0; p < chosen.size(); ++p)
    peaks.push_back({RefinePeak(differences[p], BlockOrigin(grid, chosen[p]), grid.cell),
                     static_cast<int64_t>(chosen_votes[p])});
  return peaks;
}

}  // namespace r3pm
