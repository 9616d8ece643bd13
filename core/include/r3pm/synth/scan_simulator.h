#pragma once
// A simulated structured-light / laser-line scan of a CAD mesh: what a factory
// sensor returns instead of a clean surface sample - only the surfaces the sensor
// sees (z-buffer visibility from 1..3 viewpoints), rows of a line sweep, depth
// noise, stray outliers, a part cut off by the fixture or field of view, uneven
// return density. Deterministic: the same mesh, settings and seed give the same
// cloud, bit for bit (all draws from r3pm::Rng).

#include <cstdint>
#include <vector>

#include "r3pm/common/random.h"
#include "r3pm/common/types.h"

namespace r3pm {

// Lengths marked "radii" are relative to the object radius r: the largest distance
// of a mesh vertex from the mesh's area-weighted surface centroid.
struct ScanSettings {
  // Sensor poses: directions drawn uniformly on the sphere, camera on that ray from
  // the centroid at a distance drawn in [distance_min, distance_max] radii, looking
  // at the centroid, with a random roll. Must be in [1, 16].
  int viewpoints = 1;
  // When non-empty, these are used instead of random directions (unit vectors from
  // the centroid towards each camera; any length > 0); `viewpoints` is then ignored.
  std::vector<Eigen::Vector3f> view_directions;
  double distance_min = 2.0;  // radii; must be > 1.05 (camera outside the object)
  double distance_max = 3.0;  // radii; >= distance_min

  // Rays per view. The focal length is chosen so the object's bounding sphere just
  // fits the shorter image side. Each in [8, 4096].
  int image_width = 160;
  int image_height = 120;
  // Laser-line sweep: keep every line_step-th image row (random first row per view);
  // 1 keeps every row (structured light). In [1, image_height].
  int line_step = 1;
  // Surfaces seen at a steeper angle than this (between the ray and the surface
  // normal) return nothing, as real sensors lose grazing returns. In (0, 90].
  double max_incidence_deg = 85.0;

  // Gaussian depth noise along each ray, sigma in radii (0.002 of a 50 mm radius is
  // 0.1 mm, a typical structured-light figure). Finite, in [0, 1].
  double noise_sigma = 0.002;

  // Uneven density (dark or shiny patches): density_regions balls of radius
  // density_region_radius (radii), centred on random scan points, in which each point
  // is dropped with probability density_drop. 0 regions: uniform density.
  int density_regions = 0;             // in [0, 64]
  double density_region_radius = 0.3;  // radii, > 0
  double density_drop = 0.7;           // in [0, 1]

  // Plane crop (fixture, limited field of view): a random plane keeps a fraction drawn
  // uniformly in [keep_min, keep_max] of the points. 1, 1: no crop. 0 < min <= max <= 1.
  double keep_min = 1.0;
  double keep_max = 1.0;

  // Final size including outliers; surface points are drawn without replacement.
  // 0 keeps every point; when fewer are available, all are kept (never upsampled).
  Eigen::Index target_points = 0;

  // Fraction of the final cloud that are outliers, uniform in the mesh's bounding box
  // grown by outlier_box_margin radii on every side. In [0, 0.5]; 0.0-0.05 is realistic.
  double outlier_fraction = 0.0;
  double outlier_box_margin = 0.1;  // radii, finite, >= 0
};

// Throws r3pm::Error (kInvalidArgument) naming the first setting out of range.
void ValidateScanSettings(const ScanSettings& settings);
// Throws r3pm::Error (kInvalidArgument) on a mesh without faces, a non-finite vertex or
// a face index out of range.
void ValidateScanMesh(const TriangleMesh& mesh);

// A direction uniform on the unit sphere.
Eigen::Vector3d RandomUnitVector(Rng& rng);

// The area-weighted surface centroid of a mesh and the largest vertex distance from
// it (the "radius" the settings' lengths are relative to). Throws r3pm::Error
// (kFailedPrecondition) on a mesh of zero surface area.
struct MeshExtent {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0.0;
};
MeshExtent MeasureMeshExtent(const TriangleMesh& mesh);

// The scan of `mesh`, in the mesh's own frame and units (the caller applies poses),
// without normals, in random order (outliers mixed in). Throws r3pm::Error:
// kInvalidArgument on an empty or non-finite mesh, face indices out of range or bad
// settings; kFailedPrecondition when no surface point is seen (e.g. zero-area mesh).
PointCloud SimulateScan(const TriangleMesh& mesh, const ScanSettings& settings, uint64_t seed);

// One pinhole view rendered through a z-buffer: the surface point behind each covered
// pixel centre (rows row_offset, row_offset + row_step, ...), no noise.
struct PinholeView {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();  // optical axis, any length > 0
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();       // image up; made orthogonal to forward
  double focal_px = 100.0;                             // focal length in pixels, > 0
  int width = 160;                                     // pixels, in [1, 4096]
  int height = 120;                                    // pixels, in [1, 4096]
};
// Every vertex must lie in front of the camera (depth > 0); row_step >= 1,
// 0 <= row_offset < row_step, `max_incidence_deg` as in ScanSettings. Throws
// r3pm::Error (kInvalidArgument) otherwise, or on a mesh ValidateScanMesh rejects.
Points CaptureView(const TriangleMesh& mesh, const PinholeView& view, int row_step, int row_offset,
                   double max_incidence_deg);

// The z-buffer behind CaptureView: per pixel (row-major) the depth along the optical
// axis of the nearest surface behind the pixel centre (+inf where none) and its face
// (-1 where none), for rows row_offset, row_offset + row_step, ... With near_clip > 0
// a face with a vertex nearer than near_clip (along the axis) is left out, so a scene
// may extend behind the camera; with near_clip <= 0 every vertex must lie in front.
struct DepthRender {
  int width = 0, height = 0;
  std::vector<double> depth;
  std::vector<int> face;
};
DepthRender RenderDepth(const TriangleMesh& mesh, const PinholeView& view, int row_step,
                        int row_offset, double near_clip);
// The (unnormalized) ray through image point (col, row) in pixel units (centres at +0.5).
Eigen::Vector3d PixelRay(const PinholeView& view, double col, double row);
// Whether `ray` meets `face` at more than max_incidence_deg from its normal (or the
// face is degenerate): real sensors return nothing there.
bool SeenAtGrazingAngle(const TriangleMesh& mesh, Eigen::Index face, const Eigen::Vector3d& ray,
                        double max_incidence_deg);

// Indices (ascending) of the round(keep_fraction * N) points (at least 1 of a
// non-empty cloud) on one side of a plane with a random normal from `rng`; the plane's
// shift is the matching quantile, so the kept fraction is exact. Throws r3pm::Error
// (kInvalidArgument) unless 0 < keep_fraction <= 1 and every point is finite.
std::vector<Eigen::Index> PlaneCropIndices(const Points& points, double keep_fraction, Rng& rng);

// The cloud cut by PlaneCropIndices (normals kept when present); benchmark protocol
// P1-partial uses it on its own.
PointCloud CropByPlane(const PointCloud& cloud, double keep_fraction, uint64_t seed);

}  // namespace r3pm
