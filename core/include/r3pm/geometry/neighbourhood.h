#pragma once
// The shape of a point's neighbourhood: the scatter matrix of its nearest
// neighbours about their mean, whose eigenvectors give the local plane's normal
// and whose eigenvalues say how flat the patch is (normals, plane faces, noise).

#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

// Sum over `near` of (p - mean)(p - mean)^T, the points taken from `points`.
// Zero for an empty neighbourhood.
Eigen::Matrix3f NeighbourhoodScatter(const Points& points, const std::vector<Neighbor>& near);

}  // namespace r3pm
