#pragma once
// Reading scans and CAD files, writing PLY. Formats are chosen by extension
// (case-insensitive). Every failure throws r3pm::Error naming the file and
// what is wrong with it (missing, truncated, unknown format, no vertices,
// non-finite values where they are not allowed).

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

// Point clouds: .ply (ascii, binary_little/big_endian, incl. range-grid PLYs),
// .pcd (ascii, binary, binary_compressed), .xyz/.txt/.pts/.csv text with
// "x y z [nx ny nz]" or "x,y,z[,nx,ny,nz]" per line. Mesh formats are also
// accepted: their vertices become the cloud. Non-finite points are kept (the
// caller counts and drops them; see preprocess.h) so that nothing is lost silently.
PointCloud ReadPointCloud(const std::filesystem::path& path);

// Triangle meshes: .stl (ascii + binary), .obj, .off, .ply with a face element.
// Polygons are fan-triangulated. Throws if the file has no faces or any vertex
// is non-finite.
TriangleMesh ReadMesh(const std::filesystem::path& path);

// True if the file is a mesh format, or a PLY that declares faces (peeks at the header).
bool HasFaces(const std::filesystem::path& path);

enum class PlyEncoding { kAscii, kBinaryLittleEndian };

// Writes x,y,z (+ nx,ny,nz when present) as float32.
void WritePly(const std::filesystem::path& path, const PointCloud& cloud,
              PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
// What a point may carry besides x,y,z: one named float property (e.g. an
// inspection's "deviation") and an RGB colour (red, green, blue as uchar, the
// names viewers such as MeshLab and CloudCompare show). Each is empty or has one
// entry per point.
struct PlyPointExtras {
  std::string scalar_name;
  std::vector<float> scalar;
  std::vector<std::array<uint8_t, 3>> colours;
};
// Writes x,y,z, then the scalar, then the colour. Throws kInvalidArgument when a
// list's length is not the point count or the scalar has no valid name.
void WritePly(const std::filesystem::path& path, const Points& points, const PlyPointExtras& extras,
              PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
// Writes vertices and triangle faces.
void WritePly(const std::filesystem::path& path, const TriangleMesh& mesh,
              PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace r3pm
