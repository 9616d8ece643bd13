#pragma once
// The CAD models a registrar matches against, loaded once and kept in memory:
// per model its normalization, the network's cached features, the dense cloud
// and KD-tree used for the quality figures, and the GICP target. Immutable after
// loading; shared read-only by every request.

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/common/units.h"
#include "r3pm/geometry/face_orientations.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/point_pair_votes.h"
#include "r3pm/geometry/self_symmetry.h"
#include "r3pm/geometry/shape_signature.h"
#include "r3pm/inspection/surface_distance.h"
#include "r3pm/refine/fine_registration.h"

namespace r3pm {

class R3pmNet;

struct CadLibrarySettings {
  Eigen::Index network_points = 512;  // M: CAD points the network matches against
  Eigen::Index fine_points = 4096;    // GICP target points
  // Dense cloud for fitness / RMSE / Chamfer. Distances to a sampled surface are
  // inflated by the sampling gaps, so meshes are sampled at a spacing of
  // evaluation_spacing x the bounding-box diagonal (half the default tolerance),
  // with at least evaluation_points and at most max_evaluation_points points.
  Eigen::Index evaluation_points = 8192;
  double evaluation_spacing = 0.005;
  Eigen::Index max_evaluation_points = 262144;
  uint64_t seed = 0;                          // surface sampling seed
  LengthUnit unit = LengthUnit::kMillimetre;  // unit of the CAD files (overridden by a manifest)
  FineSettings fine;                          // covariance neighbours for the GICP targets
  int threads = 1;                            // threads used while loading
};

struct CadModel {
  std::string id;                // file stem
  std::filesystem::path source;  // file it came from ("" when added in code)
  LengthUnit unit = LengthUnit::kMillimetre;
  Similarity normalization;         // CAD units -> unit sphere around the centroid
  float bounding_box_diagonal = 0;  // CAD units
  Eigen::Index mesh_triangles = 0;  // 0 for CAD models given as clouds

  Points evaluation_points;  // CAD units
  KdTree evaluation_tree;    // on evaluation_points
  Points chamfer_points;     // CAD units: evaluation_points thinned to settings.evaluation_points
  Points network_points;     // normalized
  Eigen::MatrixXf network_features;  // D x M, phi(network_points); empty without a network
  Points fine_points;      // normalized; also the verification's sample of the whole surface
  float fine_spacing = 0;  // normalized: median distance between neighbours of fine_points
  // Unit normals of fine_points: the mesh's facet normals (pointing out), or
  // fitted to 16 neighbours for a cloud (sign arbitrary: fine_normals_oriented false).
  Normals fine_normals;
  bool fine_normals_oriented = false;
  std::shared_ptr<const FineTarget> fine_target;
  // Centroid and principal axes (columns, ascending moments) of fine_points: the
  // directions the fine stage's retry shifts and turns its starts along.
  Eigen::Vector3f fine_centroid = Eigen::Vector3f::Zero();
  Eigen::Matrix3f principal_axes = Eigen::Matrix3f::Identity();
  // Normals of fine_points' plane faces, largest share first (face_orientations.h):
  // the retry's orientation starts pair the scan's faces with these.
  std::vector<FaceDirection> face_directions;
  // The rotations that map the part onto itself, in CAD units (FindSelfSymmetries
  // on the fine sample): a registration is determined only up to them. Empty
  // transforms when the sample is too small (< 64 points) or degenerate to tell.
  SelfSymmetry symmetry;
  // Shape statistics of the whole part and of its views (CAD units), which
  // identification compares a scan with before registering any candidate.
  ShapeSignature shape;
  // The part's hashed point pairs (point_pair_votes.h), for any-pose starts;
  // empty when the sample is too small or degenerate.
  std::shared_ptr<const PointPairModel> point_pairs;
  // The exact surface for inspection (inspection/surface_distance.h).
  std::shared_ptr<const SurfaceDistance> surface;
};

// A problem with one file of a directory; the rest still loads.
struct CadLoadProblem {
  std::filesystem::path file;
  std::string reason;
};

// Files a CAD directory may hold, by extension: meshes (.stl .obj .off .ply) and
// clouds (.pcd .xyz .csv .pts). Plain .txt is left out so that notes and the units
// file are never mistaken for point clouds.
bool IsCadFile(const std::filesystem::path& path);

class CadLibrary {
 public:
  // Samples a mesh (or takes a cloud) and caches everything a request needs.
  // `net` may be null (then only coarse = none works). Throws on empty input.
  static std::shared_ptr<const CadModel> BuildModel(std::string id, const PointCloud& surface,
                                                    Eigen::Index mesh_triangles, const R3pmNet* net,
                                                    const CadLibrarySettings& settings);
  static std::shared_ptr<const CadModel> BuildModel(std::string id, const TriangleMesh& mesh,
                                                    const R3pmNet* net,
                                                    const CadLibrarySettings& settings);

  // Loads every .stl/.obj/.off/.ply (meshes; PLY/PCD/XYZ clouds too) in `dir`
  // (not recursive). A `units.txt` file or `settings.unit` gives the unit.
  // Unreadable files, empty meshes and duplicate ids are reported in problems();
  // a directory that is missing or yields no model throws.
  static CadLibrary LoadDirectory(const std::filesystem::path& dir, const R3pmNet* net,
                                  const CadLibrarySettings& settings = {});

  void Add(std::shared_ptr<const CadModel> model);  // throws on a duplicate id
  const CadModel* Find(const std::string& id) const;
  const CadModel& Get(const std::string& id) const;  // throws kNotFound naming the id
  std::vector<std::string> ids() const;
  size_t size() const { return models_.size(); }
  const std::vector<CadLoadProblem>& problems() const { return problems_; }

 private:
  std::map<std::string, std::shared_ptr<const CadModel>> models_;
  std::vector<CadLoadProblem> problems_;
};

}  // namespace r3pm
