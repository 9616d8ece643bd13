#pragma once
// Registration pairs with a known transform, for training and for the benchmark
// protocols of ARCHITECTURE §6. One generator serves both, so the network is
// trained on exactly the distribution it is measured on (and on harder ones).

#include <cstdint>
#include <optional>
#include <string>

#include "r3pm/common/types.h"
#include "r3pm/synth/depth_camera.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm {

enum class PairProtocol {
  kP1,         // paper's ModelNet40 protocol: clean transformed copy
  kP1Partial,  // RPMNet's: independent samples, plane crop of each side, clipped noise
  kP2,         // simulated scan of the part vs. CAD surface samples
  kP4,         // simulated depth-camera frame at any pose vs. CAD surface samples
};
const char* ToString(PairProtocol protocol);
PairProtocol PairProtocolFromString(const std::string& text);  // "p1" | "p1-partial" | "p2" | "p4"

struct PairSettings {
  PairProtocol protocol = PairProtocol::kP1;
  Eigen::Index source_points = 2000;  // P1: 2000; P1-partial: 1024
  Eigen::Index target_points = 2000;
  double max_rotation_deg = 45.0;  // each Euler angle (x, y, z) drawn from [0, max]
  bool integer_angles = true;      // P1 draws integer degrees
  double max_translation = 0.5;    // each axis uniform in [-max, max] (unit-sphere units)
  double crop_keep = 0.7;          // P1-partial: fraction kept by the plane crop of each side
  double noise_sigma = 0.01;       // P1-partial / P2: Gaussian noise per coordinate...
  double noise_clip = 0.05;        // ...clipped at +-clip
  ScanSettings scan;               // P2: the scanner simulator's settings
  // P4: the depth camera (its distances in metres); the part's radius in metres is
  // drawn per pair in [part_radius_min_m, part_radius_max_m] (parts of 7-29 cm).
  DepthCameraSettings depth_camera;
  double part_radius_min_m = 0.035;
  double part_radius_max_m = 0.145;
};

// A shape to draw pairs from, normalized to the unit sphere: a mesh (needed by
// P2) and/or a dense surface sample (P1 / P1-partial use it when there is no mesh).
struct PairShape {
  const TriangleMesh* mesh = nullptr;
  const Points* surface = nullptr;
};

struct RegistrationPair {
  Points source;
  Points target;
  Eigen::Matrix4d source_to_target = Eigen::Matrix4d::Identity();  // ground truth
  double rotation_deg = 0.0;  // angle of the ground-truth rotation
};

// The protocols of ARCHITECTURE §6 as the benchmark runs them (and the trainer
// validates on): P1 2000 + 2000 points, clean copy; P1-partial 1024 + 1024, 70 %
// plane crop per side, noise 0.01 clipped at 0.05; P2 a 1024-point single-view
// laser-line scan (noise, 3 % outliers, a plane crop keeping 60-100 %, two
// low-density patches) against 2000 CAD surface points. Integer Euler angles in
// [0, max_rotation_deg], translation +-0.5. P4: one depth-camera frame (the
// simulator's defaults, at any pose: the camera's) of the part sized 7-29 cm, at
// most 8192 of its points (never duplicated), against 2000 CAD surface points; the
// rotation settings do not apply.
PairSettings ProtocolSettings(PairProtocol protocol, double max_rotation_deg = 45.0);

// Deterministic for (shape, settings, seed): the same inputs give the same pair, bit for bit.
RegistrationPair MakePair(const PairShape& shape, const PairSettings& settings, uint64_t seed);

// R = Rx(x) * Ry(y) * Rz(z), angles in degrees.
Eigen::Matrix3d EulerRotation(double x_deg, double y_deg, double z_deg);

}  // namespace r3pm
