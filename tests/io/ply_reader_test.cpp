#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io_test_support.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::AppendScalar;
using testing::WriteFile;

// Like the Stanford range scans: comments, obj_info, vertices, then a
// range_grid element of lists (mostly empty) that must be stepped over.
TEST(PlyReader, ReadsAsciiScanAndSkipsRangeGrid) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "scan.ply";
  WriteFile(path,
            "ply\nformat ascii 1.0\ncomment made by a test\nobj_info num_cols 3\n"
            "obj_info num_rows 2\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement range_grid 6\nproperty list uchar int vertex_indices\n"
            "end_header\n"
            "-0.06325 0.0359793 0.0420873 \n1 2 3 \n+4.5 -5e-1 6 \n1 0\n0\n1 1\n0\n1 2\n0\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 3);
  EXPECT_FALSE(cloud.has_normals());
  EXPECT_EQ(cloud.points(0, 0), -0.06325f);
  EXPECT_EQ(cloud.points(1, 0), 0.0359793f);
  EXPECT_EQ(cloud.points(2, 1), 3.0f);
  EXPECT_EQ(cloud.points(0, 2), 4.5f);
  EXPECT_EQ(cloud.points(1, 2), -0.5f);
  EXPECT_FALSE(HasFaces(path));
}

// Big-endian with every scalar type and the sized aliases, an element before
// the vertices and a list-valued range_grid after them.
TEST(PlyReader, ReadsBigEndianWithMixedTypesAndExtraElements) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "mixed.ply";
  std::string bytes =
      "ply\nformat binary_big_endian 1.0\nelement camera 1\nproperty float64 focal\n"
      "property list uint8 int32 ids\n"
      "element vertex 2\nproperty double x\nproperty char c\nproperty float32 y\n"
      "property ushort u\nproperty int16 z\nproperty uint w\nproperty int i\n"
      "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
      "element range_grid 3\nproperty list uchar int vertex_indices\nend_header\n";
  AppendScalar(bytes, 500.0, true);
  AppendScalar(bytes, std::uint8_t{2}, true);
  AppendScalar(bytes, std::int32_t{7}, true);
  AppendScalar(bytes, std::int32_t{8}, true);
  for (int v = 0; v < 2; ++v) {
    AppendScalar(bytes, 1.25 + v, true);
    AppendScalar(bytes, std::int8_t{-3}, true);
    AppendScalar(bytes, -2.5f * (v + 1), true);
    AppendScalar(bytes, std::uint16_t{65535}, true);
    AppendScalar(bytes, static_cast<std::int16_t>(-300 - v), true);
    AppendScalar(bytes, std::uint32_t{4000000000u}, true);
    AppendScalar(bytes, std::int32_t{-1}, true);
    AppendScalar(bytes, 0.0f, true);
    AppendScalar(bytes, 1.0f, true);
    AppendScalar(bytes, 0.0f, true);
    AppendScalar(bytes, std::uint8_t{200}, true);
  }
  AppendScalar(bytes, std::uint8_t{1}, true);
  AppendScalar(bytes, std::int32_t{0}, true);
  AppendScalar(bytes, std::uint8_t{0}, true);
  AppendScalar(bytes, std::uint8_t{1}, true);
  AppendScalar(bytes, std::int32_t{1}, true);
  WriteFile(path, bytes);

  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  ASSERT_TRUE(cloud.has_normals());
  EXPECT_EQ(cloud.points.col(0), Eigen::Vector3f(1.25f, -2.5f, -300.0f));
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(2.25f, -5.0f, -301.0f));
  EXPECT_EQ(cloud.normals.col(1), Eigen::Vector3f(0.0f, 1.0f, 0.0f));
}

TEST(PlyReader, FanTriangulatesPolygonsWithIntCountsAndVertexIndexName) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "cube.ply";
  const auto cube = testing::MakeQuadCube();
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 6\nproperty uchar flags\nproperty list int uint vertex_index\n"
      "property list uchar float texcoord\nend_header\n";
  for (const auto& c : cube.corners)
    for (float v : c) AppendScalar(bytes, v);
  for (const auto& quad : cube.quads) {
    AppendScalar(bytes, std::uint8_t{9});
    AppendScalar(bytes, std::int32_t{4});
    for (int index : quad) AppendScalar(bytes, static_cast<std::uint32_t>(index));
    AppendScalar(bytes, std::uint8_t{2});
    AppendScalar(bytes, 0.5f);
    AppendScalar(bytes, 0.25f);
  }
  WriteFile(path, bytes);

  EXPECT_TRUE(HasFaces(path));
  const TriangleMesh mesh = ReadMesh(path);
  ASSERT_EQ(mesh.vertices.cols(), 8);
  ASSERT_EQ(mesh.faces.cols(), 12);
  // Quad (a, b, c, d) becomes (a, b, c) and (a, c, d).
  EXPECT_EQ(mesh.faces.col(0), Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(mesh.faces.col(1), Eigen::Vector3i(0, 3, 1));
  EXPECT_EQ(mesh.faces.col(11), Eigen::Vector3i(1, 7, 5));
  EXPECT_EQ(mesh.vertices.col(7), Eigen::Vector3f(1.0f, 1.0f, 1.5f));
}

TEST(PlyReader, ReadsAsciiFacesAndPclStyleNormalNames) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "tri.PLY";
  WriteFile(path,
            "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\n"
            "property float y\r\nproperty float z\r\nproperty float normal_x\r\n"
            "property float normal_y\r\nproperty float normal_z\r\nelement face 1\r\n"
            "property list uchar int vertex_indices\r\nend_header\r\n"
            "0 0 0 0 0 1\r\n1 0 0 0 0 1\r\n0 1 0 0 0 1\r\n3 0 1 2\r\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_TRUE(cloud.has_normals());
  EXPECT_EQ(cloud.normals.col(2), Eigen::Vector3f(0, 0, 1));
  const TriangleMesh mesh = ReadMesh(path);
  ASSERT_EQ(mesh.faces.cols(), 1);
  EXPECT_EQ(mesh.faces.col(0), Eigen::Vector3i(0, 1, 2));
}

TEST(PlyReader, HasFacesIsFalseForAnEmptyFaceElement) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "nofaces.ply";
  WriteFile(path,
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
            "end_header\n1 2 3\n");
  EXPECT_FALSE(HasFaces(path));
  EXPECT_EQ(ReadPointCloud(path).size(), 1);
}

}  // namespace
}  // namespace r3pm
