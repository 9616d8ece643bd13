#include "r3pm/synth/sdf.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "r3pm/common/error.h"
#include "sdf_checks.h"

namespace r3pm {
namespace {

Eigen::AlignedBox3d Grown(Eigen::AlignedBox3d box, double margin) {
  box.min().array() -= margin;
  box.max().array() += margin;
  return box;
}

using sdf_checks::RequirePositive;

}  // namespace

Solid Union(const Solid& a, const Solid& b) {
  return {[a, b](const Eigen::Vector3d& p) { return std::min(a(p), b(p)); },
          a.bounds.merged(b.bounds)};
}

Solid Union(const std::vector<Solid>& solids) {
  if (solids.empty()) throw Error(ErrorCode::kInvalidArgument, "Union: no solids given");
  Eigen::AlignedBox3d bounds = solids.front().bounds;
  for (const Solid& s : solids) bounds.extend(s.bounds);
  return {[solids](const Eigen::Vector3d& p) {
            double d = solids.front()(p);
            for (size_t i = 1; i < solids.size(); ++i) d = std::min(d, solids[i](p));
            return d;
          },
          bounds};
}

Solid Intersect(const Solid& a, const Solid& b) {
  return {[a, b](const Eigen::Vector3d& p) { return std::max(a(p), b(p)); },
          a.bounds.intersection(b.bounds)};
}

Solid Subtract(const Solid& a, const Solid& b) {
  return {[a, b](const Eigen::Vector3d& p) { return std::max(a(p), -b(p)); }, a.bounds};
}

Solid FilletUnion(const Solid& a, const Solid& b, double radius) {
  RequirePositive(radius, "FilletUnion radius");
  // Quadratic smooth minimum: it lies at most radius / 4 below min(a, b), so the
  // fillet material stays within radius / 4 of the two boxes.
  return {[a, b, radius](const Eigen::Vector3d& p) {
            const double da = a(p);
            const double db = b(p);
            const double h = std::clamp(0.5 + 0.5 * (db - da) / radius, 0.0, 1.0);
            return db + h * (da - db) - radius * h * (1.0 - h);
          },
          Grown(a.bounds.merged(b.bounds), radius / 4.0)};
}

Solid ChamferUnion(const Solid& a, const Solid& b, double size) {
  RequirePositive(size, "ChamferUnion size");
  // The bevel is the plane a + b = size (both distances measured from their own
  // surfaces), rescaled so that it is a distance where a and b are perpendicular.
  const double offset = size / std::sqrt(2.0);
  return {[a, b, offset](const Eigen::Vector3d& p) {
            const double da = a(p);
            const double db = b(p);
            return std::min(std::min(da, db), (da + db) / std::sqrt(2.0) - offset);
          },
          Grown(a.bounds.merged(b.bounds), size)};
}

Solid Translate(const Solid& solid, const Eigen::Vector3d& offset) {
  return {[solid, offset](const Eigen::Vector3d& p) { return solid(p - offset); },
          Eigen::AlignedBox3d(solid.bounds.min() + offset, solid.bounds.max() + offset)};
}

Solid Transform(const Solid& solid, const Eigen::Isometry3d& pose) {
  const Eigen::Isometry3d inverse = pose.inverse();
  Eigen::AlignedBox3d bounds;
  for (int corner = 0; corner < 8; ++corner)
    bounds.extend(pose * solid.bounds.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)));
  return {[solid, inverse](const Eigen::Vector3d& p) { return solid(inverse * p); }, bounds};
}

}  // namespace r3pm
