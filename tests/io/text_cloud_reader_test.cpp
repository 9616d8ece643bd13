#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io_test_support.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::WriteFile;

TEST(TextCloudReader, ReadsWhitespaceXyzWithCommentsAndBlankLines) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "scan.xyz";
  WriteFile(path, "# exported by a scanner\n1 2 3\n\n\t4.5   -5 6e-1  # trailing comment\n7 8 9");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 3);
  EXPECT_FALSE(cloud.has_normals());
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(4.5f, -5.0f, 0.6f));
  EXPECT_EQ(cloud.points.col(2), Eigen::Vector3f(7, 8, 9));
}

TEST(TextCloudReader, ReadsCsvWithHeaderLineAndNormals) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "part.CSV";
  WriteFile(path, "x,y,z,nx,ny,nz\r\n0.1,0.2,0.3,0,0,1\r\n1, 2, 3, 1, 0, 0\r\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  ASSERT_TRUE(cloud.has_normals());
  EXPECT_EQ(cloud.points.col(0), Eigen::Vector3f(0.1f, 0.2f, 0.3f));
  EXPECT_EQ(cloud.normals.col(1), Eigen::Vector3f(1, 0, 0));
}

// Leica-style .pts: a point-count line, then "x y z intensity r g b".
TEST(TextCloudReader, ReadsPtsWithCountLineAndIntensityColour) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "scan.pts";
  WriteFile(path, "2\n1 2 3 -1200 10 20 30\n4 5 6 80 1 2 3\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  EXPECT_FALSE(cloud.has_normals());
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(4, 5, 6));
}

TEST(TextCloudReader, KeepsNonFinitePoints) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "holes.txt";
  WriteFile(path, "nan nan nan\n1 2 inf\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  EXPECT_FALSE(cloud.points.col(0).allFinite());
  EXPECT_TRUE(std::isinf(cloud.points(2, 1)));
}

}  // namespace
}  // namespace r3pm
