#pragma once
// Point-pair-feature voting (Drost, Ulrich, Navab and Ilic, "Model globally,
// match locally", CVPR 2010): any-pose starts for a scan of a rigid part. Every
// pair of oriented points on the part is hashed by its feature (distance, the
// two normals' angles to the line joining them, the angle between the normals);
// a pair of scan points looks up the part's pairs with the same feature, and
// each match votes for one (part point, turn about the normal) pose of the
// scan's reference point. A pose needs no guess, no descriptor training and no
// overlap beyond a patch, which is what a one-sided depth frame of a machined
// part offers.

#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {

struct PointPairSettings {
  Eigen::Index model_points = 400;  // part points hashed (farthest-point sample)
  double distance_step = 0.05;      // feature distance quantum, of the part's diameter
  int angle_bins = 15;              // bins over [0, pi] of each feature angle
  int turn_bins = 30;               // bins over 2 pi of the turn about the reference normal
  int max_pairs_per_feature = 32;   // part pairs kept per feature (an even subset beyond)
  uint64_t seed = 0;
};

struct PointPairVoteOptions {
  Eigen::Index reference_points = 60;  // leading scan points that vote (paired with every other)
  int max_poses = 16;                  // clusters returned
  double cluster_deg = 12.0;           // poses within this rotation ...
  double cluster_distance = 1.0;       // ... and this many distance steps join one cluster
};

struct PoseVote {
  Eigen::Matrix4f pose = Eigen::Matrix4f::Identity();  // scan frame -> part frame
  float votes = 0;                                     // summed over the cluster's poses
};

// The part's hashed pairs, built once per CAD model.
class PointPairModel {
 public:
  PointPairModel() = default;
  // `normals`: unit, pointing out of the part. Throws kInvalidArgument when the
  // sizes differ, fewer than 8 points are given, or a value is not finite.
  PointPairModel(const Points& points, const Normals& normals, const PointPairSettings& settings);

  bool empty() const { return points_.cols() == 0; }

  // Poses of `scene` on the part, most votes first. `scene`: a well-spread
  // sample of the scan (farthest-point order, so its first reference_points are
  // spread too); its normals unit and pointing at the sensor, i.e. out of the
  // part. Empty when the model is empty or the scene has fewer than 8 points.
  std::vector<PoseVote> Vote(const Points& scene, const Normals& scene_normals,
                             const PointPairVoteOptions& options) const;

 private:
  struct Entry {
    uint32_t point;  // the pair's reference point on the part
    float turn;      // its turn angle about the reference normal, radians
  };
  int Key(const Eigen::Vector3f& p, const Eigen::Vector3f& n, const Eigen::Vector3f& q,
          const Eigen::Vector3f& m) const;  // -1 beyond the table

  PointPairSettings settings_;
  Points points_;
  Normals normals_;
  std::vector<Eigen::Matrix3f> frames_;  // per part point: rotation taking its normal to +x
  float step_ = 0;
  int distance_bins_ = 0;
  std::vector<uint32_t> offsets_;  // CSR over keys
  std::vector<Entry> entries_;
};

// Unit normals at the columns of `at`, fitted to their `neighbours` nearest
// points of `cloud` and turned towards `viewpoint` (or, `away`, from it: a
// point inside a part turns a sample of its surface outwards).
Normals NormalsFacing(const KdTree& cloud, const Points& at, const Eigen::Vector3f& viewpoint,
                      bool away, int neighbours = 12);

// Unit normals at the columns of `at` without a viewpoint: fitted as above,
// then turned to agree with their neighbours' along a minimum spanning tree of
// `at`'s nearest-neighbour graph (Hoppe et al. 1992), each connected piece
// starting from its point furthest from the centroid, turned away from it.
// One consistent sign per piece, which may still be the wrong one as a whole.
Normals ConsistentNormals(const KdTree& cloud, const Points& at, int neighbours = 12);

}  // namespace r3pm
