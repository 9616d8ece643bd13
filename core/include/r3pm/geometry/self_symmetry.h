#pragma once
// The rotations that map a part onto itself. A registration that differs from the
// truth by one of them is physically the same placement: a six-bolt flange turned
// by 60 degrees, a shaft turned about its axis. The benchmark scores against every
// such pose (ARCHITECTURE §6, "the closest of the listed valid poses").
//
// Only rotations the surface sample itself confirms are reported: each candidate
// is checked by how far the turned sample lies from the surface, against how far
// points placed at random on the surface lie from it, on average and in the
// tail (a moved keyway is a few percent of the surface). Random or evenly
// spaced (farthest-point) samples both work. Near-symmetric
// parts (a plate whose hole is a little off centre) are therefore not symmetric.
//
// Candidates come from the principal axes of the sample's second moments, which
// any self-map must preserve: half turns about each principal axis, and, about an
// axis whose two perpendicular moments are equal, the turns of an n-fold axis
// (n <= 36) and the half turns about axes perpendicular to it (dihedral groups). Parts whose three
// moments are equal (cube-like) have no defined principal axes; for them only the symmetries about
// the computed axes are found, so the answer errs towards too few symmetries, never towards too
// many.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

// The size_slack for a sample of a meshed part: a tessellated mesh of a
// six-fold flange is not exactly six-fold, and 0.2 % of the part's radius is
// below what a scan resolves, so poses that far apart are not told apart. The
// CAD library and the benchmark's ground truth use it alike.
inline constexpr double kMeshSymmetrySlack = 0.002;

struct SelfSymmetryOptions {
  // A rotation is a symmetry when the turned sample's mean distance to the surface
  // is at most `tolerance` times the sampling baseline (the mean distance of
  // randomly placed surface points to the sample; in [1, 4]) and at most
  // `max_off_surface` of its points lie more than 3 baselines off (in [0, 0.2]).
  double tolerance = 1.15;
  double max_off_surface = 0.01;
  // Moments within this relative gap count as equal (an axis of 3+-fold symmetry
  // has exactly equal perpendicular moments; sampling blurs them). In (0, 0.5].
  double equal_moments = 0.08;
  // Added to both distance bounds, as a fraction of the sample's RMS radius: a
  // mesh of a symmetric part is itself only nearly symmetric (facets cut on a
  // grid or by a CAD exporter), by a share of its size that a dense sample
  // resolves. 0 (the default) judges the sample as it is. In [0, 0.05].
  double size_slack = 0.0;
  uint64_t seed = 0;  // how the sample is split into halves
};

struct SelfSymmetry {
  // Rigid maps about the centroid, surface frame to itself, the identity first;
  // every one verified. For a turned part: the identity and the half turns that
  // reverse its axis, since the turns about the axis are a continuum.
  std::vector<Eigen::Matrix4d> transforms;
  // Set for a turned part (every rotation about this axis through the centroid
  // maps it onto itself): unit direction in the surface frame.
  std::optional<Eigen::Vector3d> revolution_axis;

  bool symmetric() const { return transforms.size() > 1 || revolution_axis.has_value(); }
};

// `surface`: a dense, roughly uniform sample of the whole part (not a partial
// scan), at least 64 points. Throws kInvalidArgument on fewer points, a
// non-finite coordinate, a sample on one line or options out of range.
SelfSymmetry FindSelfSymmetries(const Points& surface, const SelfSymmetryOptions& options = {});

}  // namespace r3pm
