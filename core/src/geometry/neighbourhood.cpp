#include "r3pm/geometry/neighbourhood.h"

namespace r3pm {

Eigen::Matrix3f NeighbourhoodScatter(const Points& points, const std::vector<Neighbor>& near) {
  Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
  if (near.empty()) return scatter;
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const Neighbor& n : near) mean += points.col(n.index);
  mean /= static_cast<float>(near.size());
  for (const Neighbor& n : near) {
    const Eigen::Vector3f d = points.col(n.index) - mean;
    scatter += d * d.transpose();
  }
  return scatter;
}

}  // namespace r3pm
