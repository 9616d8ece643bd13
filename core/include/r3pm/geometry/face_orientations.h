#pragma once
// Rotations that lay a scan's plane faces onto a part's, whatever the start.
//
// A machined part is mostly plane faces in a few orientations, and a scan of
// it, however partial, sees some of them. The normals of the points on those
// faces cluster into a few directions (an orientation histogram); two
// directions of the scan at some angle to each other fix the rotation once
// they are paired with two of the part's at the same angle. The part has few
// such directions, so the pairings are few, and one of them is the truth
// (up to the part's own symmetries) whenever the scan sees two faces that
// are not parallel. A scan that sees faces in one direction only (the face of
// a flange, a plate from above) fixes the rotation up to a turn about that
// direction: the turns are then sampled.
//
// The rotations come without translations: the fine stage's retry finds those
// by the translation vote (translation_vote.h) and ranks the results by
// fitness.

#include <Eigen/Core>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

struct FaceDirectionOptions {
  // Points whose normal is fitted, each to its own nearest neighbours: enough
  // to span several lines of a line scan. In [4, 256].
  int neighbours = 32;
  // A point lies on a plane face when the smallest eigenvalue of its
  // neighbourhood's covariance is at most this share of their sum (0 for a
  // perfect plane, 1/3 for an isotropic blob). In (0, 1/3].
  double max_surface_variation = 0.01;
  // Normals within this angle of a direction (as lines) belong to it. In (0, 45].
  double cluster_deg = 8.0;
  int max_directions = 8;   // >= 1
  double min_share = 0.01;  // of all points, for a direction to count; in [0, 1]
  // Plane normals clustered, evenly strided (clustering is quadratic in them). >= 1.
  Eigen::Index max_cluster_normals = 1024;
};

// What the registrar uses. A scan sees a part only in part: up to 3
// orientations, each on at least 3 % of its points. A whole part: up to 8,
// each on at least 1 % of its surface (a bracket's three, a housing's bosses
// and ribs).
inline constexpr FaceDirectionOptions kScanFaceDirections{.max_directions = 3, .min_share = 0.03};
inline constexpr FaceDirectionOptions kPartFaceDirections{.max_directions = 8, .min_share = 0.01};

struct FaceDirection {
  Eigen::Vector3f direction;  // unit; its sign carries no meaning
  double share = 0;           // of all points, on faces with this normal
};

// The directions of the plane faces that carry most points, largest share
// first, from normals fitted to each point's neighbours (a scan). Fewer than
// `neighbours` points, or none on a plane, give none. Throws kInvalidArgument
// on a non-finite coordinate or options out of range.
std::vector<FaceDirection> DominantFaceDirections(const Points& points,
                                                  const FaceDirectionOptions& options = {});

// The same from each point's own unit normal (a sample of a CAD mesh, whose
// facet normals are exact: a narrow face, such as a plate's edge, that a
// fitted normal would straddle, still counts). `neighbours` and
// `max_surface_variation` are not used. Throws kInvalidArgument on a normal
// that is not unit or options out of range.
std::vector<FaceDirection> DominantFaceDirectionsOfNormals(
    const Normals& normals, const FaceDirectionOptions& options = {});

struct FaceOrientationOptions {
  // A pair of source directions matches a pair of target directions when the
  // angles between them (as lines) differ by at most this. In (0, 45].
  double angle_tolerance_deg = 8.0;
  // Two source directions closer than this (as lines) do not fix a rotation. In (0, 90).
  double min_pair_angle_deg = 25.0;
  // When no pair matches: turns sampled about each matched single direction.
  // In [1, 360].
  int axis_steps = 18;
  double distinct_deg = 5.0;  // hypotheses within this of an earlier one are dropped; [0, 180]
  int max_hypotheses = 128;   // >= 1
};

// Rotations R (source -> target) with R * source direction = +-target
// direction for a matched pair of directions (or, when no pair of the
// source's matches, for one direction, turned about it in axis_steps), the
// pairings of the largest shares first, at most max_hypotheses, pairwise
// distinct_deg apart. Empty when either side has no direction. Throws
// kInvalidArgument on options out of range or a direction that is not unit.
std::vector<Eigen::Matrix3f> FaceOrientationHypotheses(const std::vector<FaceDirection>& source,
                                                       const std::vector<FaceDirection>& target,
                                                       const FaceOrientationOptions& options = {});

}  // namespace r3pm
