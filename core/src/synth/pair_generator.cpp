#include "r3pm/synth/pair_generator.h"

#include <algorithm>
#include <cmath>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/common/rigid.h"
#include "r3pm/geometry/sampling.h"

namespace r3pm {
namespace {

constexpr double kPi = 3.14159265358979323846;

// RPMNet's crop: the `keep` fraction of points on one side of a random plane.
Points CropSide(const Points& points, double keep, uint64_t seed) {
  PointCloud cloud;
  cloud.points = points;
  return CropByPlane(cloud, keep, seed).points;
}

// Independent streams from one seed for each random decision of a pair.
uint64_t Stream(uint64_t seed, uint64_t salt) {
  return Rng(seed ^ (salt * 0x9E3779B97F4A7C15ULL)).Next();
}

Points SelectColumns(const Points& p, const std::vector<Eigen::Index>& idx) {
  Points out(3, static_cast<Eigen::Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = p.col(idx[i]);
  return out;
}

// Exactly n points: drawn without replacement, or all of them plus repeats when
// the cloud is smaller (a crop of a small cloud).
Points Resample(const Points& p, Eigen::Index n, uint64_t seed) {
  if (p.cols() == 0) throw Error(ErrorCode::kInvalidArgument, "cannot resample an empty cloud");
  if (p.cols() >= n) return SelectColumns(p, RandomIndices(p.cols(), n, seed));
  Points out(3, n);
  Rng rng(seed);
  out.leftCols(p.cols()) = p;
  for (Eigen::Index i = p.cols(); i < n; ++i) out.col(i) = p.col(rng.UniformInt(0, p.cols() - 1));
  return out;
}

void AddClippedNoise(Points& p, double sigma, double clip, uint64_t seed) {
  if (sigma <= 0) return;
  Rng rng(seed);
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    for (int d = 0; d < 3; ++d)
      p(d, i) += static_cast<float>(std::clamp(rng.Normal(0.0, sigma), -clip, clip));
}

// The generating transform maps the target onto the source (the source is the
// moved copy); Euler angles each in [0, max], translation in [-max, max].
Eigen::Matrix4d RandomPose(const PairSettings& s, uint64_t seed) {
  Rng rng(seed);
  double angles[3];
  for (double& a : angles)
    a = s.integer_angles ? static_cast<double>(rng.UniformInt(
                               0, static_cast<int64_t>(std::floor(s.max_rotation_deg))))
                         : rng.Uniform(0.0, s.max_rotation_deg);
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = EulerRotation(angles[0], angles[1], angles[2]);
  for (int d = 0; d < 3; ++d) t(d, 3) = rng.Uniform(-s.max_translation, s.max_translation);
  return t;
}

Points SurfaceOf(const PairShape& shape, Eigen::Index n, uint64_t seed) {
  if (shape.surface && shape.surface->cols() > 0) return Resample(*shape.surface, n, seed);
  if (shape.mesh) return SampleSurfaceUniform(*shape.mesh, n, seed).points;
  throw Error(ErrorCode::kInvalidArgument, "pair shape has neither a mesh nor surface points");
}

void CheckSettings(const PairSettings& s) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw Error(ErrorCode::kInvalidArgument, std::string("pair settings: ") + what);
  };
  require(s.source_points > 0 && s.target_points > 0, "point counts must be positive");
  require(std::isfinite(s.max_rotation_deg) && s.max_rotation_deg >= 0 && s.max_rotation_deg <= 180,
          "max_rotation_deg must be in [0, 180]");
  require(std::isfinite(s.max_translation) && s.max_translation >= 0,
          "max_translation must be >= 0");
  require(s.crop_keep > 0 && s.crop_keep <= 1, "crop_keep must be in (0, 1]");
  require(std::isfinite(s.noise_sigma) && s.noise_sigma >= 0 && std::isfinite(s.noise_clip) &&
              s.noise_clip >= 0,
          "noise sigma and clip must be finite and >= 0");
  require(s.part_radius_min_m > 0 && s.part_radius_min_m <= s.part_radius_max_m &&
              s.part_radius_max_m <= 10,
          "part radii must satisfy 0 < part_radius_min_m <= part_radius_max_m <= 10 m");
}

}  // namespace

const char* ToString(PairProtocol protocol) {
  switch (protocol) {
    case PairProtocol::kP1:
      return "p1";
    case PairProtocol::kP1Partial:
      return "p1-partial";
    case PairProtocol::kP2:
      return "p2";
    case PairProtocol::kP4:
      return "p4";
  }
  return "?";
}

PairProtocol PairProtocolFromString(const std::string& text) {
  if (text == "p1") return PairProtocol::kP1;
  if (text == "p1-partial") return PairProtocol::kP1Partial;
  if (text == "p2") return PairProtocol::kP2;
  if (text == "p4") return PairProtocol::kP4;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown pair protocol '" + text + "' (expected p1, p1-partial, p2 or p4)");
}

PairSettings ProtocolSettings(PairProtocol protocol, double max_rotation_deg) {
  PairSettings s;
  s.protocol = protocol;
  s.max_rotation_deg = max_rotation_deg;
  if (protocol == PairProtocol::kP1Partial) s.source_points = s.target_points = 1024;
  if (protocol == PairProtocol::kP2) {
    s.source_points = 1024;
    s.scan.viewpoints = 1;
    s.scan.keep_min = 0.6;
    s.scan.keep_max = 1.0;
    s.scan.outlier_fraction = 0.03;
    s.scan.noise_sigma = 0.004;
    s.scan.line_step = 2;
    s.scan.density_regions = 2;
    s.scan.image_width = 96;
    s.scan.image_height = 72;
  }
  if (protocol == PairProtocol::kP4) s.source_points = 8192;
  return s;
}

Eigen::Matrix3d EulerRotation(double x_deg, double y_deg, double z_deg) {
  const double k = kPi / 180.0;
  return (Eigen::AngleAxisd(x_deg * k, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(y_deg * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(z_deg * k, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

RegistrationPair MakePair(const PairShape& shape, const PairSettings& s, uint64_t seed) {
  CheckSettings(s);
  const Eigen::Matrix4d pose = RandomPose(s, Stream(seed, 1));
  RegistrationPair pair;
  Points source_frame;  // the source before it is moved
  switch (s.protocol) {
    case PairProtocol::kP1: {
      pair.target = SurfaceOf(shape, s.target_points, Stream(seed, 2));
      source_frame = s.source_points == s.target_points
                         ? pair.target
                         : SurfaceOf(shape, s.source_points, Stream(seed, 3));
      break;
    }
    case PairProtocol::kP1Partial: {
      // RPMNet: one base set, each side cropped by its own plane, resampled, jittered.
      const Eigen::Index base_n =
          std::max<Eigen::Index>(2048, std::max(s.source_points, s.target_points));
      const Points base = SurfaceOf(shape, base_n, Stream(seed, 2));
      source_frame =
          Resample(CropSide(base, s.crop_keep, Stream(seed, 3)), s.source_points, Stream(seed, 4));
      pair.target =
          Resample(CropSide(base, s.crop_keep, Stream(seed, 5)), s.target_points, Stream(seed, 6));
      AddClippedNoise(source_frame, s.noise_sigma, s.noise_clip, Stream(seed, 7));
      AddClippedNoise(pair.target, s.noise_sigma, s.noise_clip, Stream(seed, 8));
      break;
    }
    case PairProtocol::kP2: {
      if (!shape.mesh)
        throw Error(ErrorCode::kInvalidArgument, "protocol p2 needs a mesh to simulate a scan of");
      const PointCloud scan = SimulateScan(*shape.mesh, s.scan, Stream(seed, 3));
      source_frame = Resample(scan.points, s.source_points, Stream(seed, 4));
      pair.target = SurfaceOf(shape, s.target_points, Stream(seed, 2));
      break;
    }
    case PairProtocol::kP4: {
      // The frame is in the camera's frame: its pose is the camera's, not `pose`.
      if (!shape.mesh)
        throw Error(ErrorCode::kInvalidArgument, "protocol p4 needs a mesh to simulate a frame of");
      DepthCameraSettings camera = s.depth_camera;
      Rng size(Stream(seed, 9));
      camera.mesh_unit_m =
          size.Uniform(s.part_radius_min_m, s.part_radius_max_m);  // the shape's radius is 1
      const DepthFrame frame = SimulateDepthFrame(*shape.mesh, camera, Stream(seed, 3));
      pair.source = Resample(frame.cloud.points, std::min(s.source_points, frame.cloud.size()),
                             Stream(seed, 4));
      pair.target = SurfaceOf(shape, s.target_points, Stream(seed, 2));
      pair.source_to_target = InverseRigid(frame.camera_from_part);
      pair.rotation_deg =
          Eigen::AngleAxisd(Eigen::Matrix3d(frame.camera_from_part.topLeftCorner<3, 3>())).angle() *
          180.0 / kPi;
      return pair;
    }
  }
  pair.source = TransformPoints(pose, source_frame);
  pair.source_to_target = InverseRigid(pose);
  pair.rotation_deg =
      Eigen::AngleAxisd(Eigen::Matrix3d(pose.topLeftCorner<3, 3>())).angle() * 180.0 / kPi;
  return pair;
}

}  // namespace r3pm
