#pragma once
// Global pose hypotheses from the context variant's local descriptors.
//
// The local-context rows of phi (local_context.h) describe the surface around a
// point whatever the cloud's pose. Matching them between scan and CAD gives
// putative correspondences that do not depend on the coarse estimate, so a
// consensus over them (RANSAC on 3-point samples, pre-rejected by their edge
// lengths as in Buch et al.'s prerejective RANSAC) proposes poses the iterated
// soft matching never reaches when it starts more than its basin away. The fine
// stage's retry probes these as its last starts.

#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

struct ContextHypothesisOptions {
  int iterations = 20000;         // 3-point samples drawn
  float inlier_distance = 0.1f;   // normalized units: a correspondence agrees within this
  float edge_similarity = 0.85f;  // sample kept when every edge ratio is within [s, 1/s]
  float min_edge = 0.1f;          // normalized units: shorter sample edges are ill-conditioned
  int max_hypotheses = 4;         // distinct poses returned
  float distinct_rotation_deg =
      15.0f;  // closer hypotheses (and translation below inlier_distance) merge
  uint64_t seed = 0;
};

struct PoseHypothesis {
  Eigen::Matrix4f transform;  // source -> CAD, refit on its inliers
  int inliers = 0;            // correspondences within inlier_distance
};

// Poses mapping `source` onto `cad`, best supported first. Descriptors are
// D x N and D x M (columns matched by L2 distance after normalizing each to unit
// length); correspondences are each point's nearest descriptor on the other side.
// Empty when no sample survives pre-rejection. Throws kInvalidArgument on
// mismatched sizes, non-finite input, fewer than 3 points or options out of range.
std::vector<PoseHypothesis> ContextHypotheses(const Points& source,
                                              const Eigen::MatrixXf& source_descriptors,
                                              const Points& cad,
                                              const Eigen::MatrixXf& cad_descriptors,
                                              const ContextHypothesisOptions& options = {});

}  // namespace r3pm
