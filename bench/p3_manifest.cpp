#include "bench/p3_manifest.h"

#include <Eigen/Geometry>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/preprocess.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/metrics/metrics.h"

namespace r3pm::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

[[noreturn]] void Bad(const fs::path& manifest, const std::string& where, const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument,
              "manifest " + manifest.string() + ": " + where + ": " + what);
}

Eigen::Matrix4d PoseFromConf(const fs::path& conf, const fs::path& scan, const fs::path& manifest,
                             const std::string& where) {
  std::ifstream in(conf);
  if (!in) Bad(manifest, where, "cannot open pose file " + conf.string());
  const std::string wanted = scan.filename().string();
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string kind, file;
    fields >> kind >> file;
    if (kind != "bmesh" || file != wanted) continue;
    Eigen::Vector3d t;
    Eigen::Vector4d q;
    if (!(fields >> t.x() >> t.y() >> t.z() >> q[0] >> q[1] >> q[2] >> q[3]))
      Bad(manifest, where, conf.string() + ": malformed line for " + wanted + ": '" + line + "'");
    if (!t.allFinite() || !q.allFinite() || q.norm() < 1e-9)
      Bad(manifest, where, conf.string() + ": invalid pose for " + wanted);
    return StanfordConfPose(t, q);
  }
  Bad(manifest, where, conf.string() + " has no 'bmesh " + wanted + "' line");
}

Eigen::Matrix4d PoseFromMatrix(const json& m, const fs::path& manifest, const std::string& where) {
  if (!m.is_array() || m.size() != 16)
    Bad(manifest, where, "'matrix' must hold 16 numbers, row-major");
  Eigen::Matrix4d pose;
  for (int i = 0; i < 16; ++i) {
    if (!m[static_cast<size_t>(i)].is_number())
      Bad(manifest, where, "'matrix' entry " + std::to_string(i) + " is not a number");
    pose(i / 4, i % 4) = m[static_cast<size_t>(i)].get<double>();
  }
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  if (!pose.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
      r.determinant() < 0 || (pose.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    Bad(manifest, where, "'matrix' is not a rigid transform");
  return pose;
}

std::string Text(const json& entry, const char* key, const fs::path& manifest,
                 const std::string& where, const std::string& fallback = {}) {
  if (!entry.contains(key)) {
    if (fallback.empty()) Bad(manifest, where, std::string("missing '") + key + "'");
    return fallback;
  }
  if (!entry[key].is_string()) Bad(manifest, where, std::string("'") + key + "' must be a string");
  return entry[key].get<std::string>();
}

}  // namespace

Eigen::Matrix4d StanfordConfPose(const Eigen::Vector3d& t, const Eigen::Vector4d& q_xyzw) {
  const Eigen::Quaterniond q(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix().transpose();
  pose.topRightCorner<3, 1>() = t;
  return pose;
}

Manifest ReadManifest(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kNotFound, "cannot open manifest " + path.string());
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw Error(ErrorCode::kInvalidArgument,
                "manifest " + path.string() + " is not valid JSON: " + e.what());
  }
  if (!j.is_object()) Bad(path, "top level", "must be an object");
  Manifest m;
  m.name = Text(j, "name", path, "top level");
  m.root = path.parent_path() / Text(j, "root", path, "top level", ".");
  if (!fs::is_directory(m.root))
    throw Error(ErrorCode::kNotFound,
                "manifest " + path.string() + ": data directory " + m.root.string() +
                    " is not there (development data is not shipped with R3PM)");
  if (!j.contains("pairs") || !j["pairs"].is_array() || j["pairs"].empty())
    Bad(path, "top level", "'pairs' must be a non-empty array");
  for (size_t i = 0; i < j["pairs"].size(); ++i) {
    const json& e = j["pairs"][i];
    const std::string where = "pairs[" + std::to_string(i) + "]";
    if (!e.is_object()) Bad(path, where, "must be an object");
    ManifestEntry entry;
    entry.scan = m.root / Text(e, "scan", path, where);
    entry.cad = m.root / Text(e, "cad", path, where);
    for (const auto& f : {entry.scan, entry.cad})
      if (!fs::is_regular_file(f)) Bad(path, where, "file " + f.string() + " does not exist");
    try {
      entry.scan_unit = LengthUnitFromString(Text(e, "scan_unit", path, where));
      entry.cad_unit = LengthUnitFromString(Text(e, "cad_unit", path, where));
    } catch (const Error& err) {
      Bad(path, where, err.what());
    }
    const std::string centring = Text(e, "centring", path, where, "cad-centroid");
    if (centring == "cad-centroid")
      entry.centring = Centring::kCadCentroid;
    else if (centring == "transform")
      entry.centring = Centring::kTransform;
    else
      Bad(path, where, "'centring' must be cad-centroid or transform, not '" + centring + "'");
    if (!e.contains("poses") || !e["poses"].is_array() || e["poses"].empty())
      Bad(path, where, "'poses' must be a non-empty array");
    for (size_t k = 0; k < e["poses"].size(); ++k) {
      const json& p = e["poses"][k];
      const std::string pw = where + ".poses[" + std::to_string(k) + "]";
      if (p.is_object() && p.contains("matrix"))
        entry.poses.push_back(PoseFromMatrix(p["matrix"], path, pw));
      else if (p.is_object() && p.contains("file")) {
        try {
          entry.poses.push_back(ReadTransform(m.root / Text(p, "file", path, pw)));
        } catch (const Error& err) {
          Bad(path, pw, err.what());
        }
      } else if (p.is_object() && p.contains("bun_conf"))
        entry.poses.push_back(
            PoseFromConf(m.root / Text(p, "bun_conf", path, pw), entry.scan, path, pw));
      else
        Bad(path, pw,
            "must be {\"matrix\": [16 numbers]}, {\"file\": 4x4 text file} or {\"bun_conf\": "
            "FILE}");
    }
    if (e.contains("symmetry_axis") && !e["symmetry_axis"].is_null()) {
      const json& a = e["symmetry_axis"];
      if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() ||
          !a[2].is_number())
        Bad(path, where, "'symmetry_axis' must be [x, y, z] or null");
      Eigen::Vector3d axis(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
      if (!axis.allFinite() || axis.norm() < 1e-9)
        Bad(path, where, "'symmetry_axis' must be a non-zero vector");
      entry.symmetry_axis = axis.normalized();
    }
    m.entries.push_back(std::move(entry));
  }
  return m;
}

std::vector<BenchPair> MakeP3Pairs(const Manifest& manifest, const P3Settings& settings,
                                   const std::vector<uint64_t>& seeds, int limit) {
  const size_t count = limit < 0 ? manifest.entries.size()
                                 : std::min(manifest.entries.size(), static_cast<size_t>(limit));
  std::vector<BenchPair> pairs;
  for (size_t i = 0; i < count; ++i) {
    const ManifestEntry& e = manifest.entries[i];
    // The CAD model: a mesh is sampled evenly (as the CAD library does); a cloud is taken as is.
    PointCloud cad = HasFaces(e.cad) ? SampleSurfaceEven(ReadMesh(e.cad), settings.target_points, 0)
                                     : ReadPointCloud(e.cad);
    DropNonFinite(cad);
    PointCloud scan = ReadPointCloud(e.scan);
    DropNonFinite(scan);
    if (cad.size() < 16 || scan.size() < 16)
      throw Error(ErrorCode::kInvalidArgument,
                  "P3 pair " + e.scan.string() + ": too few finite points");
    // Into the CAD model's unit sphere; the scan goes to CAD units first.
    const Similarity normalize = UnitSphereNormalization(cad.points);
    const double to_cad = UnitScale(e.scan_unit, e.cad_unit);
    const Points target = normalize.Apply(cad.points);
    const Points scan_n = (static_cast<float>(to_cad) * normalize.scale) * scan.points;
    auto normalized_pose = [&](const Eigen::Matrix4d& pose_cad_units) {
      // p_t' = s (R p + t) + c' with p = p_s' / s  =>  [R | s t + c'].
      Eigen::Matrix4d p = pose_cad_units;
      p.topRightCorner<3, 1>() = normalize.scale * pose_cad_units.topRightCorner<3, 1>() +
                                 normalize.translation.cast<double>();
      return p;
    };
    const Eigen::Matrix4d pose0 = normalized_pose(e.poses[0]);
    const Points on_cad = TransformPoints(pose0, scan_n);
    for (size_t s = 0; s < seeds.size(); ++s) {
      Rng rng(PairSeed(seeds[s], i));
      const auto angle = [&] {
        return static_cast<double>(
            rng.UniformInt(0, static_cast<int64_t>(settings.max_rotation_deg)));
      };
      const double ax = angle(), ay = angle(), az = angle();
      Eigen::Matrix4d move = Eigen::Matrix4d::Identity();
      move.topLeftCorner<3, 3>() = EulerRotation(ax, ay, az);
      for (int k = 0; k < 3; ++k)
        move(k, 3) = rng.Uniform(-settings.max_translation, settings.max_translation);
      BenchPair b;
      b.shape = e.scan.filename().string();
      b.name = b.shape + "#" + std::to_string(seeds[s]);
      b.seed_index = static_cast<int>(s);
      b.source = TransformPoints(move, on_cad);
      b.target = target;
      // The source is `move` after pose 0; alternative pose k maps it by pose_k pose_0^-1 move^-1.
      const Eigen::Matrix4d undo = InverseRigid(move);
      for (const auto& pose : e.poses)
        b.ground_truth.push_back(normalized_pose(pose) * InverseRigid(pose0) * undo);
      b.initial_rotation_deg =
          RotationErrorDeg(Eigen::Matrix3d::Identity(), move.topLeftCorner<3, 3>());
      b.centring = e.centring;
      b.symmetry_axis = e.symmetry_axis;
      pairs.push_back(std::move(b));
    }
  }
  return pairs;
}

}  // namespace r3pm::bench
