#include "r3pm/pipeline/scan_geometry.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", value);
  return text;
}

[[noreturn]] void Refuse(const std::string& what) {
  throw Error(ErrorCode::kInvalidArgument, "scan geometry: " + what);
}

}  // namespace

ScanGeometry CheckScanGeometry(const Points& scan, const Eigen::Matrix4d& to_normalized,
                               bool centred, const ScanGeometryLimits& limits) {
  if (scan.cols() == 0) Refuse("the scan has no points");
  const Eigen::Matrix3d rotation = to_normalized.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = to_normalized.topRightCorner<3, 1>();
  const double scale = rotation.col(0).norm();  // scan units -> CAD radii
  const auto n = static_cast<double>(scan.cols());

  // Two passes in double, the spread in the scan's own frame: a float sum of
  // far-out points would overflow, and a far initial guess would swamp it.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double farthest_from_origin = 0.0;
  for (Eigen::Index i = 0; i < scan.cols(); ++i) {
    const Eigen::Vector3d p = scan.col(i).cast<double>();
    mean += p / n;
    farthest_from_origin = std::max(farthest_from_origin, p.norm());
  }
  ScanGeometry g;
  g.centroid = rotation * mean + translation;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < scan.cols(); ++i) {
    const Eigen::Vector3d p = scan.col(i).cast<double>();
    const Eigen::Vector3d d = scale * (p - mean);
    covariance += d * d.transpose() / n;
    g.farthest_from_centroid = std::max(g.farthest_from_centroid, d.norm());
    if (!centred)
      g.farthest_from_cad = std::max(g.farthest_from_cad, (rotation * p + translation).norm());
  }
  const double unit = 1.0 / scale;  // the CAD model's radius in scan units
  if (!(g.farthest_from_centroid <= limits.max_span))
    Refuse("its points reach " + Number(g.farthest_from_centroid * unit) +
           " from their centroid, more than " + Number(limits.max_span) +
           " times the CAD model's radius (" + Number(unit) +
           "): coordinates that large are no scan of this part (is the scan's unit right?)");
  if (!centred && !(g.farthest_from_cad <= limits.max_offset))
    Refuse("under the initial guess its points lie up to " + Number(g.farthest_from_cad * unit) +
           " from the CAD model's centre, more than " + Number(limits.max_offset) +
           " times its radius (" + Number(unit) + "): check the initial guess and the units");

  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d values = eigen.eigenvalues().cwiseMax(0.0);  // ascending
  g.spread = Eigen::Vector3d(std::sqrt(values(2)), std::sqrt(values(1)), std::sqrt(values(0)));
  if (!(g.spread(0) >= limits.min_spread))
    Refuse("its " + std::to_string(scan.cols()) + " points (nearly) coincide: they spread " +
           Number(g.spread(0) * unit) + ", less than " + Number(limits.min_spread) +
           " of the CAD model's radius (" + Number(unit) + ") (is the scan's unit right?)");
  if (!(g.spread(1) >= limits.min_flatness * g.spread(0)))
    Refuse("its points lie on a line (spread " + Number(g.spread(0) * unit) + " along it, " +
           Number(g.spread(1) * unit) + " across): a surface is needed to find a pose");
  const double spread_scan_units = g.spread(0) * unit;
  if (!(farthest_from_origin <= limits.max_origin_ratio * spread_scan_units))
    Refuse("its points lie " + Number(farthest_from_origin) + " from the origin of their frame, " +
           Number(farthest_from_origin / spread_scan_units) +
           " times their own spread: float coordinates that far out do not hold the scan's "
           "shape; send it in a frame near the part");
  return g;
}

}  // namespace r3pm
