#pragma once
// The picture of an inspection (r3pm inspect --report): the CAD model from three
// views with the aligned scan coloured by deviation on it, a colour bar, a
// histogram of the deviations and the report's figures, drawn headless with
// cairo so that it renders the same on a server without a display. The HTML
// form embeds the same PNG, so the file can be mailed or archived on its own.

#include <filesystem>
#include <string>
#include <vector>

#include "r3pm/common/types.h"
#include "r3pm/inspection/inspection.h"

namespace r3pm::report {

inline constexpr int kPictureWidth = 1600;
inline constexpr int kPictureHeight = 1000;

struct InspectionPicture {
  const TriangleMesh* mesh = nullptr;  // CAD mesh in the CAD frame, or null for a CAD cloud
  const Points* cad_points = nullptr;  // the CAD cloud, used when mesh is null
  Points scan;                         // aligned scan points, CAD frame, the mesh's unit
  std::vector<float> deviations;       // per scan point, same unit; NaN = none
  double colour_limit = 1.0;           // ± saturation of the colour map (> 0)
  double tolerance = 0.3;              // |deviation| above it is out of tolerance (> 0)
  std::string unit = "mm";             // for labels
  std::string title;                   // e.g. "angle_bracket — scan.ply"
  InspectionReport report;             // the figures of the summary
};

// A PNG of kPictureWidth x kPictureHeight. At most ~30 000 scan points are drawn
// (an even stride; points out of tolerance get a share of their own so that a
// few are never thinned away); CAD faces on a non-finite vertex and CAD points
// that are not finite are left out. Throws r3pm::Error: kInvalidArgument naming
// the field that does not fit (deviations not one per scan point, a limit or
// tolerance not finite and positive, a face index out of range), kInternal when
// cairo or Embree fails.
std::string RenderInspectionPng(const InspectionPicture& picture);

// RenderInspectionPng written to `path`. Also throws, naming the file, kNotFound
// when its folder does not exist, kInvalidArgument when it is a folder, kInternal
// when it cannot be written. The path is checked before anything is drawn.
void WriteInspectionPng(const std::filesystem::path& path, const InspectionPicture& picture);

// One self-contained HTML file: the PNG as a base64 data URI and tables of the
// report's figures (statistics, bands, coverage). Errors as WriteInspectionPng.
void WriteInspectionHtml(const std::filesystem::path& path, const InspectionPicture& picture);

}  // namespace r3pm::report
