#pragma once
// A simulated depth-camera frame of a part (RealSense / Kinect class): the camera
// 0.2-0.6 m away looking at the part in any orientation, and what such a frame
// really returns - per-pixel noise that grows with depth, a smooth depth
// distortion across the image, quantized depth, no return at grazing angles,
// lost and "flying" pixels at depth discontinuities, dropout patches, and
// optionally the table the part lies on and a neighbouring part. The cloud is in
// the camera's frame (x right, y down, z along the optical axis), as depth cameras
// deliver it; its origin is the sensor. Deterministic: the same meshes, settings
// and seed give the same frame, bit for bit. The defaults are calibrated against
// real depth frames (docs/TUNING.md).

#include <cstdint>

#include "r3pm/common/types.h"

namespace r3pm {

struct DepthCameraSettings {
  double mesh_unit_m = 0.001;  // the meshes' unit in metres (0.001: millimetres); > 0
  // The camera on a direction uniform on the sphere from the part's centre, at a
  // distance drawn in [distance_min_m, distance_max_m], looking at the centre with a
  // random roll; the part may sit off the image centre by up to aim_jitter of the
  // shorter image half-side. Distances in (0.05, 10], aim_jitter in [0, 0.8].
  double distance_min_m = 0.2;
  double distance_max_m = 0.6;
  double aim_jitter = 0.3;
  // Intrinsics: a 640 x 480 stream of a RealSense D4xx has fx = fy of about 615 px.
  int width = 640;  // pixels, in [16, 4096]
  int height = 480;
  double focal_px = 615.0;  // > 0
  // Per-pixel depth noise along the ray: sigma = noise_base_m + noise_quadratic * z^2
  // (z in metres); and a smooth distortion, a bilinear field over a distortion_cells^2
  // grid of Gaussian offsets of sigma distortion_m * (z / 0.5 m)^2. Both >= 0.
  double noise_base_m = 0.00025;
  double noise_quadratic = 0.0003;  // 1/m
  double distortion_m = 0.0008;
  int distortion_cells = 6;      // in [1, 64]
  double depth_unit_m = 0.0001;  // depth quantization step; 0: none; >= 0
  // No return where the ray meets the surface at more than this from its normal. (0, 90].
  double max_incidence_deg = 75.0;
  // A pixel whose 4-neighbour lies more than discontinuity_m deeper or shallower is on
  // a depth edge; there it returns nothing with probability edge_dropout, and else,
  // with probability flying_pixels, a depth between both sides. Shares in [0, 1].
  double discontinuity_m = 0.01;
  double edge_dropout = 0.4;
  double flying_pixels = 0.25;
  // Dropout patches (dark or shiny spots): up to hole_patches discs of a radius drawn
  // in [2, hole_radius_px] pixels on the part's image; and single pixels lost at
  // random with probability random_dropout. hole_patches in [0, 64].
  int hole_patches = 3;
  double hole_radius_px = 10.0;  // >= 2
  double random_dropout = 0.03;  // [0, 1]
  // Clutter: the table under the part (a plane touching the part on the side away
  // from the camera, seen up to table_extent part radii around it) and, when
  // SimulateDepthFrame is given one, a neighbouring part standing beside it.
  bool table = false;
  double table_extent = 2.0;  // part radii, in [0.5, 20]
  // Pixels kept: those that saw the part, dilated by roi_margin_px (clutter and
  // flying pixels around its silhouette come with it); a negative margin keeps the
  // whole image. In [-1, 512].
  int roi_margin_px = 8;
};

// Throws r3pm::Error (kInvalidArgument) naming the first setting out of range.
void ValidateDepthCameraSettings(const DepthCameraSettings& settings);

struct DepthFrame {
  PointCloud cloud;                                                // camera frame, the meshes' unit
  Eigen::Matrix4d camera_from_part = Eigen::Matrix4d::Identity();  // the truth, the meshes' unit
  double distance_m = 0.0;                                         // camera to the part's centre
  Eigen::Index part_pixels = 0;  // pixels that saw the part, before any return was lost
};

// One frame of `part` (and of `neighbour`, when not null, beside it on the table).
// Throws r3pm::Error: kInvalidArgument on bad settings or meshes (as SimulateScan);
// kFailedPrecondition when the part covers no pixel (e.g. too small to see).
DepthFrame SimulateDepthFrame(const TriangleMesh& part, const DepthCameraSettings& settings,
                              uint64_t seed, const TriangleMesh* neighbour = nullptr);

}  // namespace r3pm
