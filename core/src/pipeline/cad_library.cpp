#include "r3pm/pipeline/cad_library.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <optional>
#include <set>

#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/geometry/neighbourhood.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/net/r3pm_net.h"

namespace r3pm {
namespace {

// Salts so that the clouds sampled for different purposes are independent.
constexpr uint64_t kEvaluationSalt = 0x65766c;
constexpr uint64_t kNetworkSalt = 0x6e6574;
constexpr uint64_t kFineSalt = 0x66696e;

std::string Lowercase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// units.txt: one unit word (mm, cm, m, inch); '#' starts a comment.
std::optional<LengthUnit> ReadUnitsFile(const std::filesystem::path& dir) {
  const auto path = dir / "units.txt";
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::string line;
  while (std::getline(in, line)) {
    line = line.substr(0, line.find('#'));
    line.erase(
        std::remove_if(line.begin(), line.end(), [](unsigned char c) { return std::isspace(c); }),
        line.end());
    if (line.empty()) continue;
    try {
      return LengthUnitFromString(line);
    } catch (const Error& e) {
      throw Error(ErrorCode::kInvalidArgument, path.string() + ": " + e.what());
    }
  }
  throw Error(ErrorCode::kInvalidArgument,
              path.string() + ": no unit given (expected mm, cm, m or inch)");
}

Points Normalized(const Similarity& normalization, const Points& points) {
  return normalization.Apply(points);
}

// The median distance from a point to its nearest other point, over up to 256
// evenly strided points.
float MedianNeighbourSpacing(const KdTree& tree) {
  const Points& points = tree.points();
  if (points.cols() < 2) return 0;
  const Eigen::Index stride = std::max<Eigen::Index>(1, points.cols() / 256);
  std::vector<float> spacing;
  for (Eigen::Index i = 0; i < points.cols(); i += stride)
    spacing.push_back(std::sqrt(tree.KNearest(points.col(i), 2).back().squared_distance));
  std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
  return spacing[spacing.size() / 2];
}

// Each point's normal from the plane through its 16 nearest neighbours (sign arbitrary).
Normals FittedNormals(const KdTree& tree) {
  const Points& points = tree.points();
  constexpr int kNeighbours = 16;
  Normals normals(3, points.cols());
  if (points.cols() < kNeighbours) {
    normals.setZero();
    return normals;
  }
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Matrix3f scatter =
        NeighbourhoodScatter(points, tree.KNearest(points.col(i), kNeighbours));
    normals.col(i) = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(scatter).eigenvectors().col(0);
  }
  return normals;
}

// A cloud's fitted normals are turned away from the part's centroid: right on
// the outside of a convex part, and on most of a machined one.
std::shared_ptr<const PointPairModel> BuildPointPairs(const CadModel& model, uint64_t seed) {
  Normals outward = model.fine_normals;
  if (!model.fine_normals_oriented)
    for (Eigen::Index i = 0; i < outward.cols(); ++i)
      if (outward.col(i).dot(model.fine_points.col(i) - model.fine_centroid) < 0)
        outward.col(i) = -outward.col(i);
  try {
    return std::make_shared<const PointPairModel>(model.fine_points, outward,
                                                  PointPairSettings{.seed = seed});
  } catch (const Error&) {
    return std::make_shared<const PointPairModel>();  // too few or coincident points
  }
}

// `from_mesh`: `fine` is a sample of a mesh, with its facets' normals.
std::shared_ptr<CadModel> FinishModel(std::shared_ptr<CadModel> model, const PointCloud& evaluation,
                                      const PointCloud& network, const PointCloud& fine,
                                      bool from_mesh, const R3pmNet* net,
                                      const CadLibrarySettings& settings) {
  model->unit = settings.unit;
  model->normalization = UnitSphereNormalization(evaluation.points);
  model->bounding_box_diagonal = BoundingBoxDiagonal(evaluation.points);
  model->evaluation_points = evaluation.points;
  model->evaluation_tree = KdTree(evaluation.points);
  model->chamfer_points = Subsample(evaluation, settings.evaluation_points,
                                    SubsampleMethod::kRandom, settings.seed ^ kEvaluationSalt)
                              .points;
  model->network_points = Normalized(model->normalization, network.points);
  if (net != nullptr)
    model->network_features = net->Features(model->network_points, settings.threads);
  model->fine_points = Normalized(model->normalization, fine.points);
  // Built whatever the default method is: each request may ask for GICP or ICP.
  model->fine_target = FineTarget::Build(model->fine_points, settings.fine);
  const KdTree fine_tree(model->fine_points);
  model->fine_spacing = MedianNeighbourSpacing(fine_tree);
  model->fine_normals_oriented = from_mesh && fine.has_normals();
  model->fine_normals = model->fine_normals_oriented ? fine.normals : FittedNormals(fine_tree);
  model->fine_centroid = model->fine_points.rowwise().mean();
  const Points centred = model->fine_points.colwise() - model->fine_centroid;
  model->principal_axes =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(centred * centred.transpose()).eigenvectors();
  // A mesh sample's normals are the facets' own (normalization does not turn
  // them); a cloud's, if it has any, may be anything, so they are fitted.
  model->face_directions = from_mesh && fine.has_normals()
                               ? DominantFaceDirectionsOfNormals(fine.normals, kPartFaceDirections)
                               : DominantFaceDirections(model->fine_points, kPartFaceDirections);
  model->point_pairs = BuildPointPairs(*model, settings.seed);
  model->shape = ComputeShapeSignature(evaluation, fine.points, model->fine_normals,
                                       model->fine_normals_oriented, model->bounding_box_diagonal);
  try {
    // The bundled flange needs the slack on its default sample.
    model->symmetry =
        FindSelfSymmetries(fine.points, {.size_slack = kMeshSymmetrySlack, .seed = settings.seed});
  } catch (const Error&) {
    model->symmetry = {};  // too few or collinear points: not determined, reported as such
  }
  return model;
}

void CheckSettings(const CadLibrarySettings& s) {
  if (!(s.evaluation_spacing > 0) || !std::isfinite(s.evaluation_spacing))
    throw Error(ErrorCode::kInvalidArgument,
                "CAD library settings: evaluation_spacing must be positive");
  if (s.network_points < 16 || s.fine_points < 16 || s.evaluation_points < 16)
    throw Error(ErrorCode::kInvalidArgument,
                "CAD library settings: network, fine and evaluation point counts must be >= 16");
}

}  // namespace

bool IsCadFile(const std::filesystem::path& path) {
  static const std::set<std::string> kExtensions = {".stl", ".obj", ".off", ".ply",
                                                    ".pcd", ".xyz", ".csv", ".pts"};
  return kExtensions.count(Lowercase(path.extension().string())) > 0;
}

std::shared_ptr<const CadModel> CadLibrary::BuildModel(std::string id, const PointCloud& surface,
                                                       Eigen::Index mesh_triangles,
                                                       const R3pmNet* net,
                                                       const CadLibrarySettings& settings) {
  CheckSettings(settings);
  PointCloud cloud = surface;
  DropNonFinite(cloud);
  if (cloud.size() < 16)
    throw Error(ErrorCode::kInvalidArgument, "CAD model '" + id + "' has " +
                                                 std::to_string(cloud.size()) +
                                                 " valid points; at least 16 are needed");
  auto model = std::make_shared<CadModel>();
  model->id = std::move(id);
  model->mesh_triangles = mesh_triangles;
  const uint64_t seed = settings.seed;
  PointCloud evaluation = Subsample(cloud, settings.evaluation_points, SubsampleMethod::kRandom,
                                    seed ^ kEvaluationSalt);
  PointCloud network =
      Subsample(cloud, settings.network_points, SubsampleMethod::kFarthest, seed ^ kNetworkSalt);
  PointCloud fine =
      Subsample(cloud, settings.fine_points, SubsampleMethod::kRandom, seed ^ kFineSalt);
  model->surface = std::make_shared<const SurfaceDistance>(cloud.points);
  return FinishModel(std::move(model), evaluation, network, fine, false, net, settings);
}

std::shared_ptr<const CadModel> CadLibrary::BuildModel(std::string id, const TriangleMesh& mesh,
                                                       const R3pmNet* net,
                                                       const CadLibrarySettings& settings) {
  CheckSettings(settings);
  if (mesh.empty()) throw Error(ErrorCode::kInvalidArgument, "CAD model '" + id + "' has no faces");
  auto model = std::make_shared<CadModel>();
  model->id = std::move(id);
  model->mesh_triangles = mesh.faces.cols();
  const uint64_t seed = settings.seed;
  const double spacing = settings.evaluation_spacing * BoundingBoxDiagonal(mesh.vertices);
  const auto by_area =
      static_cast<Eigen::Index>(std::ceil(SurfaceArea(mesh) / (spacing * spacing)));
  const Eigen::Index evaluation_n =
      std::clamp(by_area, settings.evaluation_points,
                 std::max(settings.evaluation_points, settings.max_evaluation_points));
  PointCloud evaluation = SampleSurfaceUniform(mesh, evaluation_n, seed ^ kEvaluationSalt);
  PointCloud network = SampleSurfaceEven(mesh, settings.network_points, seed ^ kNetworkSalt);
  PointCloud fine = SampleSurfaceUniform(mesh, settings.fine_points, seed ^ kFineSalt);
  model->surface = std::make_shared<const SurfaceDistance>(mesh);
  return FinishModel(std::move(model), evaluation, network, fine, true, net, settings);
}

CadLibrary CadLibrary::LoadDirectory(const std::filesystem::path& dir, const R3pmNet* net,
                                     const CadLibrarySettings& settings) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw Error(ErrorCode::kNotFound,
                "CAD directory " + dir.string() + " does not exist or is not a directory");
  CadLibrarySettings effective = settings;
  if (auto unit = ReadUnitsFile(dir)) effective.unit = *unit;

  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.is_regular_file() && IsCadFile(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());

  CadLibrary library;
  std::vector<std::shared_ptr<const CadModel>> built(files.size());
  std::vector<std::string> failures(files.size());
  // Models load in parallel; each one single-threaded.
  CadLibrarySettings per_model = effective;
  per_model.threads = 1;
  ParallelFor(static_cast<std::ptrdiff_t>(files.size()), std::max(1, effective.threads),
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i) {
                  const auto& file = files[static_cast<size_t>(i)];
                  try {
                    std::string id = file.stem().string();
                    std::shared_ptr<const CadModel> model =
                        HasFaces(file) ? BuildModel(id, ReadMesh(file), net, per_model)
                                       : BuildModel(id, ReadPointCloud(file), 0, net, per_model);
                    // Built here and not shared yet: recording its file is safe.
                    std::const_pointer_cast<CadModel>(model)->source = file;
                    built[static_cast<size_t>(i)] = std::move(model);
                  } catch (const std::exception& e) {
                    failures[static_cast<size_t>(i)] = e.what();
                  }
                }
              });
  for (size_t i = 0; i < files.size(); ++i) {
    if (!failures[i].empty()) {
      library.problems_.push_back({files[i], failures[i]});
      continue;
    }
    const std::string& id = built[i]->id;
    if (library.models_.count(id)) {
      library.problems_.push_back(
          {files[i], "duplicate CAD id '" + id + "' (already loaded from " +
                         library.models_.at(id)->source.filename().string() + "); skipped"});
      continue;
    }
    library.models_.emplace(id, built[i]);
  }
  if (library.models_.empty()) {
    std::string reason = files.empty() ? "no CAD files (.stl .obj .off .ply .pcd .xyz .csv .pts)"
                                       : "no file could be loaded";
    for (const auto& p : library.problems_)
      reason += "; " + p.file.filename().string() + ": " + p.reason;
    throw Error(ErrorCode::kNotFound, "CAD directory " + dir.string() + ": " + reason);
  }
  return library;
}

void CadLibrary::Add(std::shared_ptr<const CadModel> model) {
  if (!model) throw Error(ErrorCode::kInvalidArgument, "CadLibrary::Add: null model");
  const std::string id = model->id;
  if (!models_.emplace(id, std::move(model)).second)
    throw Error(ErrorCode::kInvalidArgument, "duplicate CAD id '" + id + "'");
}

const CadModel* CadLibrary::Find(const std::string& id) const {
  auto it = models_.find(id);
  return it == models_.end() ? nullptr : it->second.get();
}

const CadModel& CadLibrary::Get(const std::string& id) const {
  if (const CadModel* m = Find(id)) return *m;
  // The message reaches clients in gRPC metadata (8 KiB by default): a long id or
  // a large library is cut, so the answer stays NOT_FOUND.
  constexpr size_t kEchoedIdLength = 64, kListedIds = 20;
  const std::string echoed = id.size() <= kEchoedIdLength
                                 ? "'" + id + "'"
                                 : "'" + id.substr(0, kEchoedIdLength) + "...' (" +
                                       std::to_string(id.size()) + " characters)";
  std::string known;
  size_t listed = 0;
  for (const auto& [k, v] : models_) {
    if (listed++ == kListedIds) {
      known += " and " + std::to_string(models_.size() - kListedIds) + " more";
      break;
    }
    known += (known.empty() ? "" : ", ") + k;
  }
  throw Error(ErrorCode::kNotFound, "unknown CAD id " + echoed + " (loaded: " + known + ")");
}

std::vector<std::string> CadLibrary::ids() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : models_) out.push_back(k);
  return out;
}

}  // namespace r3pm
