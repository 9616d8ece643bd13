#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/synth/marching_tetrahedra.h"

namespace r3pm {
namespace {

constexpr int kMarginSamples = 2;
constexpr int kBlockCells = 4;
constexpr int64_t kMaxSamples = int64_t{1} << 28;

std::string Describe(const Eigen::Vector3d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) +
         ")";
}

double Evaluate(const Solid& solid, const Eigen::Vector3d& p) {
  const double value = solid(p);
  if (!std::isfinite(value))
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSdf: the solid's distance at " + Describe(p) + " is not finite");
  return value;
}

}  // namespace

SdfGrid SampleSdf(const Solid& solid, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSdf: spacing must be positive and finite, got " + std::to_string(spacing));
  const Eigen::AlignedBox3d& bounds = solid.bounds;
  if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite())
    throw Error(ErrorCode::kInvalidArgument, "SampleSdf: the solid's bounds are empty or infinite");

  SdfGrid grid;
  grid.spacing = spacing;
  const Eigen::Vector3d cells_needed =
      (bounds.sizes() / spacing).array().ceil() + 2 * kMarginSamples;
  // Counted in double first: the integer product of three huge sides would overflow.
  if ((cells_needed.array() + 1.0).prod() > static_cast<double>(kMaxSamples))
    throw Error(ErrorCode::kInvalidArgument,
                "SampleSdf: spacing " + std::to_string(spacing) + " over bounds of size " +
                    Describe(bounds.sizes()) + " needs more than " + std::to_string(kMaxSamples) +
                    " samples; use a coarser spacing");
  const Eigen::Vector3i cells = cells_needed.cast<int>();
  grid.size = cells.array() + 1;
  const int64_t total = int64_t{grid.size.x()} * grid.size.y() * grid.size.z();
  grid.origin = bounds.center() - 0.5 * spacing * cells.cast<double>();

  // Coarse pass: a block whose centre is farther from the surface than the block
  // reaches (plus two samples, the longest edge a crossing can sit on) holds no
  // crossing, and only the sign of its samples matters.
  const Eigen::Vector3i blocks = (cells.array() + kBlockCells - 1) / kBlockCells;
  const double reach = std::sqrt(3.0) * kBlockCells * spacing / 2.0 + 2.0 * spacing;
  std::vector<float> block_value(static_cast<size_t>(blocks.prod()));
  std::vector<uint8_t> exact(static_cast<size_t>(total), 0);
  for (int bz = 0; bz < blocks.z(); ++bz)
    for (int by = 0; by < blocks.y(); ++by)
      for (int bx = 0; bx < blocks.x(); ++bx) {
        const Eigen::Vector3d center =
            grid.origin +
            spacing * kBlockCells * (Eigen::Vector3d(bx, by, bz).array() + 0.5).matrix();
        const double value = Evaluate(solid, center);
        block_value[static_cast<size_t>(bx + blocks.x() * (by + blocks.y() * bz))] =
            static_cast<float>(value);
        if (std::abs(value) > kSdfLipschitzBound * reach) continue;
        for (int z = bz * kBlockCells; z <= std::min((bz + 1) * kBlockCells, cells.z()); ++z)
          for (int y = by * kBlockCells; y <= std::min((by + 1) * kBlockCells, cells.y()); ++y)
            for (int x = bx * kBlockCells; x <= std::min((bx + 1) * kBlockCells, cells.x()); ++x)
              exact[static_cast<size_t>(x + grid.size.x() * (y + int64_t{grid.size.y()} * z))] = 1;
      }

  const float nudge = static_cast<float>(1e-3 * spacing);
  grid.values.resize(static_cast<size_t>(total));
  size_t index = 0;
  for (int z = 0; z < grid.size.z(); ++z)
    for (int y = 0; y < grid.size.y(); ++y)
      for (int x = 0; x < grid.size.x(); ++x, ++index) {
        float value;
        if (exact[index]) {
          value =
              static_cast<float>(Evaluate(solid, grid.origin + spacing * Eigen::Vector3d(x, y, z)));
          if (std::abs(value) < nudge) value = nudge;
        } else {
          const int bx = std::min(x / kBlockCells, blocks.x() - 1);
          const int by = std::min(y / kBlockCells, blocks.y() - 1);
          const int bz = std::min(z / kBlockCells, blocks.z() - 1);
          value = block_value[static_cast<size_t>(bx + blocks.x() * (by + blocks.y() * bz))];
        }
        grid.values[index] = value;
      }
  return grid;
}

}  // namespace r3pm
