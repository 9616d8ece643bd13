// STL (ascii and binary), OBJ and OFF fixtures written here from one quad cube.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "io_test_support.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::AppendScalar;
using testing::MakeQuadCube;
using testing::WriteFile;

std::vector<std::array<int, 3>> CubeTriangles() {
  std::vector<std::array<int, 3>> triangles;
  for (const auto& q : MakeQuadCube().quads) {
    triangles.push_back({q[0], q[1], q[2]});
    triangles.push_back({q[0], q[2], q[3]});
  }
  return triangles;
}

std::string AsciiStl() {
  const auto cube = MakeQuadCube();
  std::string text = "solid cube exported by test\n";
  for (const auto& t : CubeTriangles()) {
    text += "  facet normal 0 0 0\n    outer loop\n";
    for (int index : t) {
      const auto& c = cube.corners[index];
      text += "      vertex " + std::to_string(c[0]) + " " + std::to_string(c[1]) + " " +
              std::to_string(c[2]) + "\n";
    }
    text += "    endloop\n  endfacet\n";
  }
  return text + "endsolid cube exported by test\n";
}

// Binary STL whose 80-byte header starts with "solid", as many exporters write it.
std::string BinaryStl() {
  const auto cube = MakeQuadCube();
  std::string bytes = "solid binary but not ascii";
  bytes.resize(80, ' ');
  const auto triangles = CubeTriangles();
  AppendScalar(bytes, static_cast<std::uint32_t>(triangles.size()));
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) AppendScalar(bytes, 0.0f);
    for (int index : t)
      for (float v : cube.corners[index]) AppendScalar(bytes, v);
    AppendScalar(bytes, std::uint16_t{0});
  }
  return bytes;
}

// Every triangle read back has the same corner positions, in the same order,
// as the cube's; and corners shared between triangles were welded.
void ExpectCube(const TriangleMesh& mesh) {
  const auto cube = MakeQuadCube();
  const auto expected = CubeTriangles();
  ASSERT_EQ(mesh.faces.cols(), static_cast<Eigen::Index>(expected.size()));
  EXPECT_EQ(mesh.vertices.cols(), 8);
  for (std::size_t t = 0; t < expected.size(); ++t)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(testing::Corner(mesh.vertices, mesh.faces(k, t)), cube.corners[expected[t][k]])
          << "triangle " << t << " corner " << k;
}

TEST(StlReader, ReadsAsciiAndWeldsSharedCorners) {
  r3pm::testing::TempDir dir;
  WriteFile(dir / "cube.stl", AsciiStl());
  EXPECT_TRUE(HasFaces(dir / "cube.stl"));
  ExpectCube(ReadMesh(dir / "cube.stl"));
  EXPECT_EQ(ReadPointCloud(dir / "cube.stl").size(), 8);
}

TEST(StlReader, DetectsBinaryBySizeEvenWhenHeaderSaysSolid) {
  r3pm::testing::TempDir dir;
  WriteFile(dir / "cube.STL", BinaryStl());
  ExpectCube(ReadMesh(dir / "cube.STL"));
}

TEST(ObjReader, ReadsCornerFormsAndNegativeIndicesIgnoringOtherRecords) {
  r3pm::testing::TempDir dir;
  const auto cube = MakeQuadCube();
  std::string text = "# cube\nmtllib cube.mtl\no cube\n";
  for (const auto& c : cube.corners)
    text += "v " + std::to_string(c[0]) + " " + std::to_string(c[1]) + " " + std::to_string(c[2]) +
            " 1.0\nvn 0 0 1\nvt 0.5 0.5\n";
  text += "g sides\nusemtl grey\ns 1\n";
  const char* forms[] = {"%d", "%d/1", "%d/1/1", "%d//1", "%d", "%d/2"};
  for (std::size_t f = 0; f < cube.quads.size(); ++f) {
    text += "f";
    for (int index : cube.quads[f]) {
      // Quads 4 and 5 count back from the end (-8 is the first vertex).
      const int written = f >= 4 ? index - 8 : index + 1;
      char corner[32];
      std::snprintf(corner, sizeof(corner), forms[f], written);
      text += std::string(" ") + corner;
    }
    text += "\n";
  }
  text += "l 1 2\n";
  WriteFile(dir / "cube.obj", text);
  ExpectCube(ReadMesh(dir / "cube.obj"));
}

TEST(OffReader, ReadsCommentsAndCountsOnTheNextLine) {
  r3pm::testing::TempDir dir;
  const auto cube = MakeQuadCube();
  std::string text = "OFF\n# a cube\n8 6 12\n";
  for (const auto& c : cube.corners)
    text += std::to_string(c[0]) + " " + std::to_string(c[1]) + " " + std::to_string(c[2]) + "\n";
  for (const auto& q : cube.quads)
    text += "4 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " + std::to_string(q[2]) +
            " " + std::to_string(q[3]) + "  255 0 0\n";
  WriteFile(dir / "cube.off", text);
  ExpectCube(ReadMesh(dir / "cube.off"));
}

TEST(OffReader, ReadsNormalsOfNoffAndSkipsColoursOfCoff) {
  r3pm::testing::TempDir dir;
  WriteFile(dir / "n.off", "NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n");
  const PointCloud with_normals = ReadPointCloud(dir / "n.off");
  ASSERT_TRUE(with_normals.has_normals());
  EXPECT_EQ(with_normals.normals.col(1), Eigen::Vector3f(0, 0, 1));
  WriteFile(dir / "c.off",
            "COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
            "3 0 1 2\n");
  const TriangleMesh mesh = ReadMesh(dir / "c.off");
  EXPECT_EQ(mesh.vertices.col(2), Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(mesh.faces.cols(), 1);
}

}  // namespace
}  // namespace r3pm
