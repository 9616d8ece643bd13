#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>

#include "r3pm/common/error.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/marching_tetrahedra.h"

namespace r3pm {
namespace {

Eigen::Vector3f Extent(const TriangleMesh& mesh) {
  return mesh.vertices.rowwise().maxCoeff() - mesh.vertices.rowwise().minCoeff();
}

// Envelopes from the dimension table in cad_parts.cpp, sorted so that the check does
// not depend on which axis a part was modelled along.
std::vector<float> SortedExtent(const TriangleMesh& mesh) {
  const Eigen::Vector3f e = Extent(mesh);
  std::vector<float> sorted(e.data(), e.data() + 3);
  std::sort(sorted.begin(), sorted.end());
  return sorted;
}

TEST(CranfieldParts, NamesAreTheFileStems) {
  std::vector<std::string> names;
  for (CranfieldPart part : AllCranfieldParts()) names.push_back(PartName(part));
  EXPECT_EQ(names, (std::vector<std::string>{"base_plate", "pendulum", "separator", "round_peg",
                                             "square_peg", "shaft", "angle_bracket", "flange"}));
}

TEST(CranfieldParts, EveryPartIsClosedWithItsPublishedEnvelope) {
  const std::map<std::string, std::vector<float>> envelope = {
      {"base_plate", {10, 100, 160}},  {"pendulum", {8, 32, 126}},   {"separator", {20, 30, 100}},
      {"round_peg", {14, 14, 40}},     {"square_peg", {10, 10, 40}}, {"shaft", {12, 12, 120}},
      {"angle_bracket", {40, 50, 60}}, {"flange", {32, 100, 100}}};
  for (CranfieldPart part : AllCranfieldParts()) {
    const std::string name = PartName(part);
    SCOPED_TRACE(name);
    const TriangleMesh mesh = GenerateCranfieldPart(part);
    ASSERT_FALSE(mesh.empty());
    EXPECT_TRUE(IsClosedAndOriented(mesh));
    EXPECT_GT(SignedVolume(mesh), 0.0);
    // The bundled library stores these as binary PLY: 12 bytes a vertex, 13 a face.
    EXPECT_LT(12 * mesh.vertices.cols() + 13 * mesh.faces.cols(), 400 * 1024);
    const std::vector<float> extent = SortedExtent(mesh);
    const float cell = envelope.at(name)[2] / 96.0f;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(extent[k], envelope.at(name)[k], cell) << "axis " << k;
  }
}

TEST(CranfieldParts, ShaftVolumeMatchesItsDrawing) {
  // d12 x 120 with 1 x 45 deg chamfers: a cylinder less two conical rings.
  const double cylinder = std::numbers::pi * 36.0 * 120.0;
  const double frustum = std::numbers::pi * 1.0 / 3.0 * (25.0 + 30.0 + 36.0);
  const double expected = cylinder - 2.0 * (std::numbers::pi * 36.0 - frustum);
  const double volume = SignedVolume(GenerateCranfieldPart(CranfieldPart::kShaft));
  EXPECT_NEAR(volume, expected, 0.02 * expected);
}

TEST(CranfieldParts, FlangeHasItsBoreAndBoltHoles) {
  // Pappus over the half-section, less six d9 holes through the 12 mm disc.
  const TriangleMesh mesh = GenerateCranfieldPart(CranfieldPart::kFlange);
  const double ring = std::numbers::pi * (50.0 * 50.0 - 12.5 * 12.5) * 12.0 +
                      std::numbers::pi * (25.0 * 25.0 - 12.5 * 12.5) * 20.0;
  const double holes = 6.0 * std::numbers::pi * 4.5 * 4.5 * 12.0;
  const double expected = ring - holes;  // chamfers and the hub bevel change it by < 1 %
  EXPECT_NEAR(SignedVolume(mesh), expected, 0.02 * expected);
}

TEST(CranfieldParts, RejectsUnknownPartsAndResolutions) {
  EXPECT_THROW(GenerateCranfieldPart(static_cast<CranfieldPart>(99)), Error);
  EXPECT_THROW(PartName(static_cast<CranfieldPart>(-1)), Error);
  EXPECT_THROW(GenerateCranfieldPart(CranfieldPart::kShaft, 2), Error);
  EXPECT_THROW(GenerateRandomPart(1, -5), Error);
}

TEST(RandomParts, TwentySeedsGiveClosedPlausibleParts) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE(seed);
    const TriangleMesh mesh = GenerateRandomPart(seed);
    ASSERT_FALSE(mesh.empty());
    EXPECT_TRUE(IsClosedAndOriented(mesh));
    EXPECT_GT(SignedVolume(mesh), 0.0);
    const Eigen::Vector3f extent = Extent(mesh);
    EXPECT_GT(extent.maxCoeff(), 20.0f);   // sizes are drawn in [30, 200] mm
    EXPECT_LT(extent.maxCoeff(), 400.0f);  // compounds reach beyond their first part
    EXPECT_GT(extent.minCoeff(), 1.0f);
  }
}

TEST(RandomParts, SameSeedGivesTheSameMeshBitForBit) {
  const TriangleMesh a = GenerateRandomPart(12345);
  const TriangleMesh b = GenerateRandomPart(12345);
  ASSERT_EQ(a.vertices.cols(), b.vertices.cols());
  ASSERT_EQ(a.faces.cols(), b.faces.cols());
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all());
  EXPECT_TRUE((a.faces.array() == b.faces.array()).all());
}

TEST(RandomParts, DifferentSeedsGiveDifferentMeshes) {
  std::set<std::pair<Eigen::Index, float>> signatures;
  for (uint64_t seed = 100; seed < 110; ++seed) {
    const TriangleMesh mesh = GenerateRandomPart(seed, 32);
    signatures.insert({mesh.faces.cols(), mesh.vertices.sum()});
  }
  EXPECT_EQ(signatures.size(), 10u);
}

}  // namespace
}  // namespace r3pm
