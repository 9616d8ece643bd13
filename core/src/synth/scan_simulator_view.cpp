// One sensor view as a z-buffer: exact visibility for any mesh, and each covered
// pixel back-projects to the true surface point (depth is interpolated as 1/z,
// which is linear in screen space for a planar triangle).

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument, "CaptureView: " + what);
}

struct Camera {
  Eigen::Vector3d position, right, up, forward;
  double focal = 0, cx = 0, cy = 0;
};

Camera MakeCamera(const PinholeView& view) {
  if (!view.position.allFinite() || !view.forward.allFinite() || !view.up.allFinite())
    Fail("view position, forward and up must be finite");
  if (!std::isfinite(view.focal_px) || view.focal_px <= 0.0)
    Fail("focal_px must be finite and > 0, got " + std::to_string(view.focal_px));
  if (view.width < 1 || view.width > 4096 || view.height < 1 || view.height > 4096)
    Fail("image size must be in [1, 4096], got " + std::to_string(view.width) + " x " +
         std::to_string(view.height));
  if (view.forward.norm() == 0.0) Fail("forward must not be zero");
  Camera camera;
  camera.position = view.position;
  camera.forward = view.forward.normalized();
  const Eigen::Vector3d up = view.up - view.up.dot(camera.forward) * camera.forward;
  if (up.norm() < 1e-9 * std::max(1.0, view.up.norm())) Fail("up must not be parallel to forward");
  camera.up = up.normalized();
  camera.right = camera.up.cross(camera.forward);
  camera.focal = view.focal_px;
  camera.cx = 0.5 * view.width;
  camera.cy = 0.5 * view.height;
  return camera;
}

// Screen position (u right, v down, pixel units) and depth along the optical axis.
struct Projected {
  double u, v, z;
};

}  // namespace

DepthRender RenderDepth(const TriangleMesh& mesh, const PinholeView& view, int row_step,
                        int row_offset, double near_clip) {
  ValidateScanMesh(mesh);
  const Camera camera = MakeCamera(view);
  if (row_step < 1) Fail("row_step must be >= 1, got " + std::to_string(row_step));
  if (row_offset < 0 || row_offset >= row_step)
    Fail("row_offset must be in [0, row_step), got " + std::to_string(row_offset));
  if (!std::isfinite(near_clip)) Fail("near_clip must be finite");

  std::vector<Projected> projected(static_cast<size_t>(mesh.vertices.cols()));
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) {
    const Eigen::Vector3d q = mesh.vertices.col(i).cast<double>() - camera.position;
    const double z = q.dot(camera.forward);
    if (near_clip <= 0.0 && !(z > 0.0))
      Fail("mesh vertex " + std::to_string(i) + " is not in front of the camera");
    projected[static_cast<size_t>(i)] = {camera.cx + camera.focal * q.dot(camera.right) / z,
                                         camera.cy - camera.focal * q.dot(camera.up) / z, z};
  }

  DepthRender render;
  render.width = view.width;
  render.height = view.height;
  const int width = view.width;
  const int height = view.height;
  const auto pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  render.depth.assign(pixels, std::numeric_limits<double>::infinity());
  render.face.assign(pixels, -1);
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Projected& a = projected[static_cast<size_t>(mesh.faces(0, f))];
    const Projected& b = projected[static_cast<size_t>(mesh.faces(1, f))];
    const Projected& c = projected[static_cast<size_t>(mesh.faces(2, f))];
    if (near_clip > 0.0 && std::min({a.z, b.z, c.z}) < near_clip) continue;  // behind the lens
    const double area = (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u);
    if (std::abs(area) < 1e-12) continue;  // seen edge-on: covers no pixel centre
    // Pixel centres at (col + 0.5, row + 0.5) inside the triangle's bounding box.
    const int col_lo = std::max(0, static_cast<int>(std::ceil(std::min({a.u, b.u, c.u}) - 0.5)));
    const int col_hi =
        std::min(width - 1, static_cast<int>(std::floor(std::max({a.u, b.u, c.u}) - 0.5)));
    int row_lo = std::max(0, static_cast<int>(std::ceil(std::min({a.v, b.v, c.v}) - 0.5)));
    const int row_hi =
        std::min(height - 1, static_cast<int>(std::floor(std::max({a.v, b.v, c.v}) - 0.5)));
    row_lo += ((row_offset - row_lo) % row_step + row_step) % row_step;  // first swept row
    for (int row = row_lo; row <= row_hi; row += row_step) {
      const double pv = row + 0.5;
      for (int col = col_lo; col <= col_hi; ++col) {
        const double pu = col + 0.5;
        const double wa = ((b.u - pu) * (c.v - pv) - (b.v - pv) * (c.u - pu)) / area;
        const double wb = ((c.u - pu) * (a.v - pv) - (c.v - pv) * (a.u - pu)) / area;
        const double wc = 1.0 - wa - wb;
        if (wa < 0.0 || wb < 0.0 || wc < 0.0) continue;
        const double z = 1.0 / (wa / a.z + wb / b.z + wc / c.z);
        const size_t pixel =
            static_cast<size_t>(row) * static_cast<size_t>(width) + static_cast<size_t>(col);
        if (z < render.depth[pixel]) {
          render.depth[pixel] = z;
          render.face[pixel] = static_cast<int>(f);
        }
      }
    }
  }
  return render;
}

Eigen::Vector3d PixelRay(const PinholeView& view, double col, double row) {
  const Camera camera = MakeCamera(view);
  return camera.forward + camera.right * ((col - camera.cx) / camera.focal) -
         camera.up * ((row - camera.cy) / camera.focal);
}

bool SeenAtGrazingAngle(const TriangleMesh& mesh, Eigen::Index face, const Eigen::Vector3d& ray,
                        double max_incidence_deg) {
  const Eigen::Vector3d va = mesh.vertices.col(mesh.faces(0, face)).cast<double>();
  const Eigen::Vector3d normal =
      (mesh.vertices.col(mesh.faces(1, face)).cast<double>() - va)
          .cross(mesh.vertices.col(mesh.faces(2, face)).cast<double>() - va);
  const double norm = normal.norm() * ray.norm();
  const double min_cos = std::cos(max_incidence_deg * 3.14159265358979323846 / 180.0);
  return norm == 0.0 || std::abs(normal.dot(ray)) < min_cos * norm;
}

Points CaptureView(const TriangleMesh& mesh, const PinholeView& view, int row_step, int row_offset,
                   double max_incidence_deg) {
  if (!(max_incidence_deg > 0.0 && max_incidence_deg <= 90.0))
    Fail("max_incidence_deg must be in (0, 90], got " + std::to_string(max_incidence_deg));
  const DepthRender render = RenderDepth(mesh, view, row_step, row_offset, 0.0);
  const Camera camera = MakeCamera(view);
  std::vector<Eigen::Vector3f> hits;
  for (int row = row_offset; row < render.height; row += row_step) {
    for (int col = 0; col < render.width; ++col) {
      const size_t pixel =
          static_cast<size_t>(row) * static_cast<size_t>(render.width) + static_cast<size_t>(col);
      if (render.face[pixel] < 0) continue;
      const Eigen::Vector3d ray = camera.forward +
                                  camera.right * ((col + 0.5 - camera.cx) / camera.focal) -
                                  camera.up * ((row + 0.5 - camera.cy) / camera.focal);
      if (SeenAtGrazingAngle(mesh, render.face[pixel], ray, max_incidence_deg)) continue;
      hits.push_back((camera.position + render.depth[pixel] * ray).cast<float>());
    }
  }
  Points points(3, static_cast<Eigen::Index>(hits.size()));
  for (size_t i = 0; i < hits.size(); ++i) points.col(static_cast<Eigen::Index>(i)) = hits[i];
  return points;
}

}  // namespace r3pm
