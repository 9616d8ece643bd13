#pragma once
// Local geometric context, the "context" variant's addition to phi: what the
// surface around each point looks like, whatever the cloud's pose.
//
// For every point c, up to `neighbors` points of its radius-r ball are chosen
// spread over the ball by distance rank (the point itself first), so a dense CAD
// sample and a sparse scan describe the same patch. Normals come from the PCA of
// the whole ball; their sign is unknown (scans carry no consistent orientation),
// so each neighbour j contributes the sign-free point-pair feature
//   ( |d| / r,  |n_c . d^|,  |n_j . d^|,  |n_c . n_j|,  curvature_j ),  d = p_j - p_c,
// which no rotation or translation of the cloud changes. A shared MLP over these
// features and a max over the neighbours give the point's local descriptor
// (PointNet on the neighbourhood, as RPMNet's PPF features, without normals as input).

#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/net/layers.h"
#include "r3pm/net/weights.h"

namespace r3pm {

// kLocalPairInputs x (N * neighbors), point-major: column c * neighbors + i is
// neighbour i of point c. The same memory as the trainer's N x k x 5 tensor.
// A ball with fewer points than `neighbors` repeats them (the max is unchanged).
// Throws kInvalidArgument on an empty or non-finite cloud, neighbors < 1 or a
// radius that is not positive and finite.
Eigen::MatrixXf LocalPairFeatures(const Points& points, int neighbors, float radius,
                                  int threads = 1);

struct LocalContextNet {
  std::vector<LinearLayer> layers;  // kLocalPairInputs -> ... -> D_local, ReLU after each
  int neighbors = 0;
  float radius = 0.0f;
  Eigen::Index dim() const { return layers.empty() ? 0 : layers.back().out(); }
};

// Copies the local.* tensors of validated weights; empty layers for the paper's variant.
LocalContextNet LocalContextNetFromWeights(const Weights& weights);

// The D_local x N local descriptors of `points` into `out`.
void LocalContextFeatures(const LocalContextNet& net, const Points& points, int threads,
                          Eigen::Ref<Eigen::MatrixXf> out);

}  // namespace r3pm
