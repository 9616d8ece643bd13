#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "io_test_support.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::AppendScalar;
using testing::WriteFile;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string Header(const std::string& fields, const std::string& sizes, const std::string& types,
                   const std::string& counts, int width, int height, const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         sizes + "\nTYPE " + types + "\nCOUNT " + counts + "\nWIDTH " + std::to_string(width) +
         "\nHEIGHT " + std::to_string(height) + "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(width * height) + "\nDATA " + data + "\n";
}

TEST(PcdReader, ReadsAsciiWithNormalsAndSkipsOtherFields) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "normals.pcd";
  WriteFile(path, Header("x y z normal_x normal_y normal_z curvature rgb", "4 4 4 4 4 4 4 4",
                         "F F F F F F F F", "1 1 1 1 1 1 1 1", 2, 1, "ascii") +
                      "0.0054215998 0.11349 0.040748999 -0.16 -0.45 -0.87 0.003 4.2108e+06\n"
                      "1 2 3 0 0 1 0 1\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  ASSERT_TRUE(cloud.has_normals());
  EXPECT_EQ(cloud.points(0, 0), 0.0054215998f);
  EXPECT_EQ(cloud.normals(2, 0), -0.87f);
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(1, 2, 3));
}

// The oldest headers PCL ships (bun01.pcd): "VERSION .5", no VIEWPOINT, no COUNT.
TEST(PcdReader, ToleratesVersion05HeaderWithoutCountAndViewpoint) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "old.pcd";
  WriteFile(path,
            "# .PCD v.5 - Point Cloud Data file format\nVERSION .5\nFIELDS x y z\nSIZE 4 4 4\n"
            "TYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n0.1 0.2 0.3\n\n4 5 6\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(4, 5, 6));
}

TEST(PcdReader, ReadsBinaryWithDoubleAndIntegerFields) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "binary.pcd";
  std::string bytes =
      Header("x y z intensity _", "8 4 2 4 1", "F F I U U", "1 1 1 1 3", 3, 1, "binary");
  for (int i = 0; i < 3; ++i) {
    AppendScalar(bytes, 0.5 * i);
    AppendScalar(bytes, -1.0f * i);
    AppendScalar(bytes, static_cast<std::int16_t>(100 * i));
    AppendScalar(bytes, std::uint32_t{77});
    bytes.append(3, '\0');  // padding field
  }
  WriteFile(path, bytes);
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 3);
  EXPECT_FALSE(cloud.has_normals());
  EXPECT_EQ(cloud.points.col(2), Eigen::Vector3f(1.0f, -2.0f, 200.0f));
}

// binary_compressed: the record bytes in field-by-field (SoA) order, LZF-compressed.
// An organized 3 x 2 cloud with NaN points keeps them, in order.
TEST(PcdReader, ReadsBinaryCompressedOrganizedCloudKeepingNaNs) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "compressed.pcd";
  const int width = 3;
  const int height = 2;
  const int n = width * height;
  std::string x, y, z, rgba;
  for (int i = 0; i < n; ++i) {
    const bool hole = i == 1 || i == 4;
    AppendScalar(x, hole ? kNaN : 0.25f * i);
    AppendScalar(y, hole ? kNaN : 1.0f);  // repeated: compresses to back-references
    AppendScalar(z, hole ? kNaN : 2.0f);
    AppendScalar(rgba, std::uint32_t{0xff00ff00});
  }
  const std::string soa = x + y + z + rgba;
  const std::string compressed = testing::LzfCompressForTest(soa);
  ASSERT_LT(compressed.size(), soa.size());  // the fixture really has back-references
  std::string bytes =
      Header("x y z rgba", "4 4 4 4", "F F F U", "1 1 1 1", width, height, "binary_compressed");
  AppendScalar(bytes, static_cast<std::uint32_t>(compressed.size()));
  AppendScalar(bytes, static_cast<std::uint32_t>(soa.size()));
  bytes += compressed;
  WriteFile(path, bytes);

  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), n);
  EXPECT_TRUE(std::isnan(cloud.points(0, 1)));
  EXPECT_TRUE(std::isnan(cloud.points(2, 4)));
  EXPECT_EQ(cloud.points.col(0), Eigen::Vector3f(0.0f, 1.0f, 2.0f));
  EXPECT_EQ(cloud.points.col(5), Eigen::Vector3f(1.25f, 1.0f, 2.0f));
}

TEST(PcdReader, KeepsNaNWrittenAsTextInAscii) {
  r3pm::testing::TempDir dir;
  const auto path = dir / "nan.pcd";
  WriteFile(path,
            Header("x y z", "4 4 4", "F F F", "1 1 1", 2, 1, "ascii") + "nan nan nan\n1 2 3\n");
  const PointCloud cloud = ReadPointCloud(path);
  ASSERT_EQ(cloud.size(), 2);
  EXPECT_TRUE(std::isnan(cloud.points(0, 0)));
}

}  // namespace
}  // namespace r3pm
