// The depth-camera frame: place the camera, build the scene (part, table,
// neighbour), render it through the z-buffer, then the sensor's faults in a fixed
// order - grazing angles, depth edges (lost or flying pixels), dropout patches,
// random dropout, depth noise and distortion, quantization - and back-project the
// surviving pixels of the region of interest. Every draw comes from one Rng in
// that order, so a seed reproduces the frame.

#include "r3pm/synth/depth_camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm {
namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void BadSetting(const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument, "depth camera settings: " + what);
}

bool InRange(double value, double lo, double hi) {
  return value >= lo && value <= hi;
}

// A rotation uniform on SO(3) (a random axis and an angle with the Haar density).
Eigen::Matrix3d RandomRotation(Rng& rng) {
  const double u1 = rng.Uniform(), u2 = rng.Uniform(0.0, 2 * kPi), u3 = rng.Uniform(0.0, 2 * kPi);
  const Eigen::Quaterniond q(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                             std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3));
  return q.normalized().toRotationMatrix();
}

// A unit vector orthogonal to `v`.
Eigen::Vector3d Orthogonal(const Eigen::Vector3d& v) {
  const Eigen::Vector3d helper =
      std::abs(v.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return v.cross(helper).normalized();
}

// The scene's meshes in one, with the face count of each part to tell them apart.
struct Scene {
  TriangleMesh mesh;
  Eigen::Index part_faces = 0;
};

void Append(TriangleMesh& scene, const TriangleMesh& mesh, const Eigen::Matrix3d& rotation,
            const Eigen::Vector3d& translation) {
  const Eigen::Index v0 = scene.vertices.cols(), f0 = scene.faces.cols();
  scene.vertices.conservativeResize(3, v0 + mesh.vertices.cols());
  scene.faces.conservativeResize(3, f0 + mesh.faces.cols());
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
    scene.vertices.col(v0 + i) =
        (rotation * mesh.vertices.col(i).cast<double>() + translation).cast<float>();
  scene.faces.rightCols(mesh.faces.cols()) = mesh.faces.array() + static_cast<int>(v0);
}

// A square of side `side` around `centre` in the plane of normal `normal`, as a
// grid of small triangles, so that the part behind the camera's near plane can be
// left out face by face.
TriangleMesh Plane(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, double side) {
  constexpr int kCells = 24;
  const Eigen::Vector3d a = Orthogonal(normal), b = normal.cross(a);
  TriangleMesh plane;
  plane.vertices.resize(3, (kCells + 1) * (kCells + 1));
  for (int i = 0; i <= kCells; ++i)
    for (int j = 0; j <= kCells; ++j)
      plane.vertices.col(i * (kCells + 1) + j) =
          (centre + side * ((i / double(kCells) - 0.5) * a + (j / double(kCells) - 0.5) * b))
              .cast<float>();
  plane.faces.resize(3, 2 * kCells * kCells);
  int f = 0;
  for (int i = 0; i < kCells; ++i) {
    for (int j = 0; j < kCells; ++j) {
      const int v = i * (kCells + 1) + j;
      plane.faces.col(f++) << v, v + 1, v + kCells + 1;
      plane.faces.col(f++) << v + 1, v + kCells + 2, v + kCells + 1;
    }
  }
  return plane;
}

// The lowest offset of `mesh` (rotated by `rotation` about the origin) along `up`.
double LowestAlong(const TriangleMesh& mesh, const Eigen::Matrix3d& rotation,
                   const Eigen::Vector3d& up) {
  double lowest = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
    lowest = std::min(lowest, (rotation * mesh.vertices.col(i).cast<double>()).dot(up));
  return lowest;
}

// Pixels within `margin` (Chebyshev distance) of a set pixel.
std::vector<char> Dilate(const std::vector<char>& mask, int width, int height, int margin) {
  std::vector<char> rows(mask.size(), 0), out(mask.size(), 0);
  for (int r = 0; r < height; ++r) {
    int last = -1 - margin;  // the latest set column at or left of c
    for (int c = 0; c < width; ++c) {
      if (mask[size_t(r) * size_t(width) + size_t(c)]) last = c;
      if (c - last <= margin) rows[size_t(r) * size_t(width) + size_t(c)] = 1;
    }
    last = width + margin;
    for (int c = width - 1; c >= 0; --c) {
      if (mask[size_t(r) * size_t(width) + size_t(c)]) last = c;
      if (last - c <= margin) rows[size_t(r) * size_t(width) + size_t(c)] = 1;
    }
  }
  for (int c = 0; c < width; ++c) {
    int last = -1 - margin;
    for (int r = 0; r < height; ++r) {
      if (rows[size_t(r) * size_t(width) + size_t(c)]) last = r;
      if (r - last <= margin) out[size_t(r) * size_t(width) + size_t(c)] = 1;
    }
    last = height + margin;
    for (int r = height - 1; r >= 0; --r) {
      if (rows[size_t(r) * size_t(width) + size_t(c)]) last = r;
      if (last - r <= margin) out[size_t(r) * size_t(width) + size_t(c)] = 1;
    }
  }
  return out;
}

// Bilinear interpolation of a (cells + 1)^2 grid of values over the image.
double Bilinear(const std::vector<double>& grid, int cells, double x, double y) {
  const double gx = std::clamp(x, 0.0, 1.0) * cells, gy = std::clamp(y, 0.0, 1.0) * cells;
  const int i = std::min(static_cast<int>(gx), cells - 1),
            j = std::min(static_cast<int>(gy), cells - 1);
  const double fx = gx - i, fy = gy - j;
  const auto at = [&](int a, int b) { return grid[size_t(b) * size_t(cells + 1) + size_t(a)]; };
  return (1 - fy) * ((1 - fx) * at(i, j) + fx * at(i + 1, j)) +
         fy * ((1 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
}

}  // namespace

void ValidateDepthCameraSettings(const DepthCameraSettings& s) {
  if (!(std::isfinite(s.mesh_unit_m) && s.mesh_unit_m > 0))
    BadSetting("mesh_unit_m must be finite and > 0, got " + std::to_string(s.mesh_unit_m));
  if (!(InRange(s.distance_min_m, 0.05, 10.0) && InRange(s.distance_max_m, s.distance_min_m, 10.0)))
    BadSetting("distances must satisfy 0.05 <= distance_min_m <= distance_max_m <= 10 m, got " +
               std::to_string(s.distance_min_m) + " and " + std::to_string(s.distance_max_m));
  if (!InRange(s.aim_jitter, 0.0, 0.8))
    BadSetting("aim_jitter must be in [0, 0.8], got " + std::to_string(s.aim_jitter));
  if (s.width < 16 || s.width > 4096 || s.height < 16 || s.height > 4096)
    BadSetting("image size must be in [16, 4096], got " + std::to_string(s.width) + " x " +
               std::to_string(s.height));
  if (!(std::isfinite(s.focal_px) && s.focal_px > 0)) BadSetting("focal_px must be finite and > 0");
  const auto share = [](const char* name, double value) {
    if (!InRange(value, 0.0, 1.0))
      BadSetting(std::string(name) + " must be in [0, 1], got " + std::to_string(value));
  };
  share("noise_base_m", s.noise_base_m);
  share("noise_quadratic", s.noise_quadratic);
  share("distortion_m", s.distortion_m);
  share("depth_unit_m", s.depth_unit_m);
  if (s.distortion_cells < 1 || s.distortion_cells > 64)
    BadSetting("distortion_cells must be in [1, 64], got " + std::to_string(s.distortion_cells));
  if (!(s.max_incidence_deg > 0 && s.max_incidence_deg <= 90))
    BadSetting("max_incidence_deg must be in (0, 90], got " + std::to_string(s.max_incidence_deg));
  if (!(std::isfinite(s.discontinuity_m) && s.discontinuity_m > 0))
    BadSetting("discontinuity_m must be > 0");
  share("edge_dropout", s.edge_dropout);
  share("flying_pixels", s.flying_pixels);
  share("random_dropout", s.random_dropout);
  if (s.hole_patches < 0 || s.hole_patches > 64) BadSetting("hole_patches must be in [0, 64]");
  if (!InRange(s.hole_radius_px, 2.0, 1024.0)) BadSetting("hole_radius_px must be in [2, 1024]");
  if (!InRange(s.table_extent, 0.5, 20.0)) BadSetting("table_extent must be in [0.5, 20] radii");
  if (s.roi_margin_px < -1 || s.roi_margin_px > 512)
    BadSetting("roi_margin_px must be in [-1, 512]");
}

DepthFrame SimulateDepthFrame(const TriangleMesh& part, const DepthCameraSettings& s, uint64_t seed,
                              const TriangleMesh* neighbour) {
  ValidateDepthCameraSettings(s);
  ValidateScanMesh(part);
  if (neighbour) ValidateScanMesh(*neighbour);
  const MeshExtent extent = MeasureMeshExtent(part);
  Rng rng(seed);

  // The camera, in the part's frame and units.
  DepthFrame frame;
  const Eigen::Vector3d direction = RandomUnitVector(rng);
  frame.distance_m = rng.Uniform(s.distance_min_m, s.distance_max_m);
  const double distance = frame.distance_m / s.mesh_unit_m;
  const Eigen::Vector3d up0 = Orthogonal(direction);
  const Eigen::Vector3d up_roll = Eigen::AngleAxisd(rng.Uniform(0.0, 2 * kPi), direction) * up0;
  const double half_fov = std::atan(0.5 * std::min(s.width, s.height) / s.focal_px);
  const Eigen::Vector3d aim_axis = Eigen::AngleAxisd(rng.Uniform(0.0, 2 * kPi), direction) * up0;
  const Eigen::Vector3d forward =
      Eigen::AngleAxisd(s.aim_jitter * rng.Uniform() * half_fov, aim_axis) * (-direction);
  PinholeView view;
  view.position = extent.centre + distance * direction;
  view.forward = forward;
  view.up = (up_roll - up_roll.dot(forward) * forward).normalized();
  view.focal_px = s.focal_px;
  view.width = s.width;
  view.height = s.height;
  const Eigen::Vector3d right = view.up.cross(forward);

  // The scene: the part, the table under it on the side away from the camera, a
  // neighbour standing on the table beside it.
  Scene scene;
  Append(scene.mesh, part, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  scene.part_faces = part.faces.cols();
  Eigen::Vector3d table_up = direction;
  for (int tries = 0; tries < 64; ++tries) {  // facing the camera at 17-90 deg
    table_up = RandomUnitVector(rng);
    if (table_up.dot(direction) > 0.3) break;
  }
  const double table_height =
      LowestAlong(part, Eigen::Matrix3d::Identity(), table_up) - extent.centre.dot(table_up);
  const Eigen::Vector3d table_centre = extent.centre + table_height * table_up;
  if (s.table)
    Append(scene.mesh, Plane(table_centre, table_up, 2.0 * s.table_extent * extent.radius),
           Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  if (neighbour) {
    const MeshExtent other = MeasureMeshExtent(*neighbour);
    const Eigen::Matrix3d turn = RandomRotation(rng);
    const Eigen::Vector3d side =
        Eigen::AngleAxisd(rng.Uniform(0.0, 2 * kPi), table_up) * Orthogonal(table_up);
    // Beside the part with a gap, resting on the table plane.
    Eigen::Vector3d place = table_centre + 1.05 * (extent.radius + other.radius) * side;
    const double lowest = LowestAlong(*neighbour, turn, table_up);
    place += -lowest * table_up - (place - table_centre).dot(table_up) * table_up;
    Append(scene.mesh, *neighbour, turn, place);
  }

  const double near_clip = 0.05 / s.mesh_unit_m;
  const DepthRender render = RenderDepth(scene.mesh, view, 1, 0, near_clip);
  const int width = render.width, height = render.height;
  const size_t pixels = render.depth.size();
  std::vector<char> on_part(pixels, 0);
  for (size_t p = 0; p < pixels; ++p)
    on_part[p] = render.face[p] >= 0 && render.face[p] < scene.part_faces;
  frame.part_pixels = std::count(on_part.begin(), on_part.end(), 1);
  if (frame.part_pixels == 0)
    throw Error(
        ErrorCode::kFailedPrecondition,
        "SimulateDepthFrame: the part covers no pixel (too small or too far for the camera)");
  const std::vector<char> roi = s.roi_margin_px < 0
                                    ? std::vector<char>(pixels, 1)
                                    : Dilate(on_part, width, height, s.roi_margin_px);

  // Depth in metres per pixel; NaN: no return.
  std::vector<double> z(pixels, std::numeric_limits<double>::quiet_NaN());
  for (size_t p = 0; p < pixels; ++p) {
    if (render.face[p] < 0) continue;
    const int row = static_cast<int>(p / size_t(width)), col = static_cast<int>(p % size_t(width));
    if (SeenAtGrazingAngle(scene.mesh, render.face[p], PixelRay(view, col + 0.5, row + 0.5),
                           s.max_incidence_deg))
      continue;
    z[p] = render.depth[p] * s.mesh_unit_m;
  }
  // Depth edges, judged on the clean depth: lost, or a mix of both sides.
  std::vector<double> edged = z;
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const size_t p = size_t(row) * size_t(width) + size_t(col);
      if (std::isnan(z[p]) || !roi[p]) continue;
      double far = z[p];
      bool edge = false;
      for (const auto& [dr, dc] :
           {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
        const int r = row + dr, c = col + dc;
        if (r < 0 || c < 0 || r >= height || c >= width) continue;
        const double other =
            render.face[size_t(r) * size_t(width) + size_t(c)] < 0
                ? std::numeric_limits<double>::infinity()
                : render.depth[size_t(r) * size_t(width) + size_t(c)] * s.mesh_unit_m;
        if (std::abs(other - z[p]) > s.discontinuity_m) {
          edge = true;
          if (std::isfinite(other)) far = std::max(far, other);
        }
      }
      if (!edge) continue;
      if (rng.Uniform() < s.edge_dropout) {
        edged[p] = std::numeric_limits<double>::quiet_NaN();
      } else if (far > z[p] && rng.Uniform() < s.flying_pixels) {
        edged[p] = z[p] + rng.Uniform(0.15, 0.85) * (far - z[p]);
      }
    }
  }
  z = std::move(edged);
  // Dropout patches on the part's image, then single pixels.
  const auto patches = rng.UniformInt(0, s.hole_patches);
  std::vector<size_t> part_index;
  for (size_t p = 0; p < pixels; ++p)
    if (on_part[p]) part_index.push_back(p);
  for (int64_t k = 0; k < patches; ++k) {
    const size_t centre =
        part_index[size_t(rng.UniformInt(0, static_cast<int64_t>(part_index.size()) - 1))];
    const double radius = rng.Uniform(2.0, s.hole_radius_px);
    const int cr = static_cast<int>(centre / size_t(width)),
              cc = static_cast<int>(centre % size_t(width));
    const int reach = static_cast<int>(std::ceil(radius));
    for (int r = std::max(0, cr - reach); r <= std::min(height - 1, cr + reach); ++r)
      for (int c = std::max(0, cc - reach); c <= std::min(width - 1, cc + reach); ++c)
        if ((r - cr) * (r - cr) + (c - cc) * (c - cc) <= radius * radius)
          z[size_t(r) * size_t(width) + size_t(c)] = std::numeric_limits<double>::quiet_NaN();
  }
  // Noise: white per pixel, plus a smooth distortion field; then quantization.
  const int cells = s.distortion_cells;
  std::vector<double> field(size_t(cells + 1) * size_t(cells + 1));
  for (double& value : field) value = rng.Normal();
  std::vector<Eigen::Vector3f> kept;
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const size_t p = size_t(row) * size_t(width) + size_t(col);
      if (!roi[p] || std::isnan(z[p])) continue;
      if (rng.Uniform() < s.random_dropout) continue;
      double depth = z[p];
      depth += rng.Normal(0.0, s.noise_base_m + s.noise_quadratic * depth * depth);
      depth += s.distortion_m * (depth / 0.5) * (depth / 0.5) *
               Bilinear(field, cells, (col + 0.5) / width, (row + 0.5) / height);
      if (s.depth_unit_m > 0) depth = std::round(depth / s.depth_unit_m) * s.depth_unit_m;
      if (!(depth > 0)) continue;
      // Camera frame: x right, y down, z along the axis (right-handed; the
      // renderer's image columns run along `right`, which is -x); the meshes' unit.
      const double zu = depth / s.mesh_unit_m;
      kept.emplace_back(static_cast<float>(-(col + 0.5 - 0.5 * width) * zu / s.focal_px),
                        static_cast<float>((row + 0.5 - 0.5 * height) * zu / s.focal_px),
                        static_cast<float>(zu));
    }
  }
  frame.cloud.points.resize(3, static_cast<Eigen::Index>(kept.size()));
  for (size_t i = 0; i < kept.size(); ++i)
    frame.cloud.points.col(static_cast<Eigen::Index>(i)) = kept[i];

  Eigen::Matrix3d camera_rotation;
  camera_rotation.row(0) = -right.transpose();
  camera_rotation.row(1) = -view.up.transpose();
  camera_rotation.row(2) = forward.transpose();
  frame.camera_from_part.topLeftCorner<3, 3>() = camera_rotation;
  frame.camera_from_part.topRightCorner<3, 1>() = -camera_rotation * view.position;
  return frame;
}

}  // namespace r3pm
