#pragma once
// Where a binary finds the data it ships with: the trained weights, the CAD
// library served by default and the sample scan. They live in <prefix>/share/r3pm
// (models/, cad/, samples/) beside the installed binaries in <prefix>/bin; the
// build tree has the same folder, linked to the sources, so a binary finds its
// data wherever the tree or the install is moved. Nothing is compiled in.

#include <filesystem>

namespace r3pm {

// The nearest <folder>/share/r3pm above the running executable's folder (up to
// three levels: <prefix>/bin, <build>/server, <build>/core/cli), or, when there
// is none, the folder an install would have: <executable folder>/../share/r3pm.
std::filesystem::path BundledDataDir();

// BundledDataDir()/models/r3pm-default.r3w: the weights used without --model / R3PM_MODEL.
std::filesystem::path DefaultModelPath();

// BundledDataDir()/cad: the CAD library served without --cad-dir / R3PM_CAD_DIR.
std::filesystem::path DefaultCadDir();

// BundledDataDir()/samples/<name>: a bundled scan, e.g. angle_bracket_scan.ply.
std::filesystem::path BundledSample(const std::filesystem::path& name);

}  // namespace r3pm
