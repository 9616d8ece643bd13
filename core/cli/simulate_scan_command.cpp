// r3pm simulate-scan: a realistic partial scan of a mesh at a known pose, for
// demos, tests and trying the service without a scanner: a laser-line /
// structured-light scan at a pose given here, or a depth-camera frame (in the
// camera's frame, at the pose the simulated camera saw the part).

#include <iostream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/common/rigid.h"
#include "r3pm/common/units.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/synth/depth_camera.h"
#include "r3pm/synth/pair_generator.h"
#include "r3pm/synth/scan_simulator.h"

namespace r3pm::cli {

Command AddSimulateScanCommand(CLI::App& app) {
  struct Args {
    std::string mesh, out, pose_out;
    uint64_t seed = 0;
    int viewpoints = 1;
    long points = 4000;
    double noise = 0.002, outliers = 0.01, keep = 1.0;
    double angles[3] = {20, -10, 35};
    double translation[3] = {12, -7, 30};
    std::string sensor = "laser", unit = "mm";
    double distance_min = 0.2, distance_max = 0.6;
    bool table = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("simulate-scan",
                                     "Simulate a partial sensor scan of a mesh at a known pose");
  sub->add_option("--mesh", args->mesh, "CAD mesh")->required()->check(CLI::ExistingFile);
  sub->add_option("-o,--out", args->out, "Output scan (PLY)")->required();
  sub->add_option("--pose-out", args->pose_out, "Write the ground truth scan -> CAD 4x4 here");
  sub->add_option("--seed", args->seed, "Simulation seed")->capture_default_str();
  sub->add_option("--viewpoints", args->viewpoints, "Sensor viewpoints (1-3 typical)")
      ->capture_default_str();
  sub->add_option("--points", args->points, "Points in the scan")->capture_default_str();
  sub->add_option("--noise", args->noise, "Depth noise sigma, fraction of the part radius")
      ->capture_default_str();
  sub->add_option("--outliers", args->outliers, "Outlier fraction")->capture_default_str();
  sub->add_option("--keep", args->keep, "Fraction kept by a random plane crop")
      ->capture_default_str();
  sub->add_option("--rx", args->angles[0], "Pose: rotation about x (deg)")->capture_default_str();
  sub->add_option("--ry", args->angles[1], "Pose: rotation about y (deg)")->capture_default_str();
  sub->add_option("--rz", args->angles[2], "Pose: rotation about z (deg)")->capture_default_str();
  sub->add_option("--tx", args->translation[0], "Pose: translation x (mesh units)")
      ->capture_default_str();
  sub->add_option("--ty", args->translation[1], "Pose: translation y")->capture_default_str();
  sub->add_option("--tz", args->translation[2], "Pose: translation z")->capture_default_str();
  sub->add_option(
         "--sensor", args->sensor,
         "laser: a line / structured-light scan at the pose above; depth-camera: one frame of a "
         "depth camera at a random pose (--points, --viewpoints, --noise, --keep and the pose "
         "are not used), in the camera's frame")
      ->check(CLI::IsMember({"laser", "depth-camera"}))
      ->capture_default_str();
  sub->add_option("--unit", args->unit, "depth-camera: the mesh's unit (mm, cm, m, inch)")
      ->capture_default_str();
  sub->add_option("--distance-min", args->distance_min, "depth-camera: nearest camera distance, m")
      ->capture_default_str();
  sub->add_option("--distance-max", args->distance_max, "depth-camera: farthest camera distance, m")
      ->capture_default_str();
  sub->add_flag("--table", args->table, "depth-camera: the table the part lies on is in the frame");
  return [args] {
    const TriangleMesh mesh = ReadMesh(args->mesh);
    if (args->sensor == "depth-camera") {
      DepthCameraSettings settings;
      settings.mesh_unit_m = MetresPerUnit(LengthUnitFromString(args->unit));
      settings.distance_min_m = args->distance_min;
      settings.distance_max_m = args->distance_max;
      settings.table = args->table;
      const DepthFrame frame = SimulateDepthFrame(mesh, settings, args->seed);
      WritePly(args->out, frame.cloud);
      if (!args->pose_out.empty())
        WriteTransform(args->pose_out, InverseRigid(frame.camera_from_part),
                       "ground truth scan -> CAD transform (row-major 4x4) of " + args->out);
      std::cout << "wrote " << frame.cloud.size() << " points to " << args->out << " (camera at "
                << frame.distance_m << " m)\n";
      return 0;
    }
    ScanSettings settings;
    settings.viewpoints = args->viewpoints;
    settings.noise_sigma = args->noise;
    settings.outlier_fraction = args->outliers;
    settings.keep_min = settings.keep_max = args->keep;
    settings.target_points = args->points;
    PointCloud scan = SimulateScan(mesh, settings, args->seed);
    // The scan is reported in a sensor frame: CAD -> scan is the given pose.
    Eigen::Matrix4d cad_to_scan = Eigen::Matrix4d::Identity();
    cad_to_scan.topLeftCorner<3, 3>() =
        EulerRotation(args->angles[0], args->angles[1], args->angles[2]);
    cad_to_scan.topRightCorner<3, 1>() =
        Eigen::Vector3d(args->translation[0], args->translation[1], args->translation[2]);
    scan.points = TransformPoints(cad_to_scan, scan.points);
    WritePly(args->out, scan);
    const Eigen::Matrix4d scan_to_cad = InverseRigid(cad_to_scan);
    if (!args->pose_out.empty())
      WriteTransform(args->pose_out, scan_to_cad,
                     "ground truth scan -> CAD transform (row-major 4x4) of " + args->out);
    std::cout << "wrote " << scan.size() << " points to " << args->out << "\n";
    return 0;
  };
}

}  // namespace r3pm::cli
