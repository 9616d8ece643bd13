#pragma once
// Procedural CAD-like parts. Solids are described as signed distance functions
// (boxes, cylinders, holes, slots, chamfers, unions) and meshed with marching
// tetrahedra, which gives closed, watertight meshes with no interior faces.
// Deterministic: the same parameters (or seed) give the same mesh, bit for bit.

#include <cstdint>
#include <string>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

// The Cranfield assembly benchmark parts (dimensions in mm, after Collins et al.
// 1985) plus two common fixtures.
enum class CranfieldPart {
  kBasePlate,
  kPendulum,
  kSeparator,
  kRoundPeg,
  kSquarePeg,
  kShaft,
  kAngleBracket,
  kFlange
};
std::vector<CranfieldPart> AllCranfieldParts();
std::string PartName(CranfieldPart part);  // file stem, e.g. "base_plate"

// Meshes a bundled part. `resolution`: grid cells along the longest side (4 to 1024).
// The marching-tetrahedra mesh is then simplified by edge collapse within 5 % of a
// cell, so flat faces cost few triangles: at the default every part stays below
// 20k faces (< 400 KB as binary PLY), closed and outward-wound. Models sit in their
// own frame (plates on z = 0, round parts along +z); see the table in cad_parts.cpp.
TriangleMesh GenerateCranfieldPart(CranfieldPart part, int resolution = 96);

// A random industrial part (plates with holes and slots, L/T/U brackets, flanges with
// bolt circles, stepped shafts with keyways, gears, housings, unions of these),
// for training data, 30 to 200 mm across. Different seeds give different shapes; the
// same seed gives the same mesh bit for bit. Always closed and non-empty (a draw
// whose features erase it is redrawn). Simplified like GenerateCranfieldPart.
TriangleMesh GenerateRandomPart(uint64_t seed, int resolution = 64);

}  // namespace r3pm
