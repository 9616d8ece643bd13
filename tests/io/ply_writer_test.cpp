#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <limits>

#include "io_test_support.h"
#include "r3pm/common/random.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

// Values that stress a text round trip: tiny, huge, negative, many digits.
PointCloud AwkwardCloud(bool with_normals) {
  PointCloud cloud;
  cloud.points.resize(3, 5);
  cloud.points << 0.1f, -1e-30f, 3.4e38f, 1.0f / 3.0f, -0.0f,  //
      123456.789f, 7.0f, -2.5e-7f, 0.3f, 1e10f,                //
      -0.06325f, 0.0359793f, 0.0420873f, 9.99999e-5f, 2.0f;
  if (with_normals) {
    cloud.normals = cloud.points;
    cloud.normals.colwise().normalize();
  }
  return cloud;
}

bool BitIdentical(const Eigen::Matrix3Xf& a, const Eigen::Matrix3Xf& b) {
  return a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0;
}

class PlyRoundTrip : public ::testing::TestWithParam<PlyEncoding> {};

TEST_P(PlyRoundTrip, CloudWithNormalsReadsBackBitIdentical) {
  r3pm::testing::TempDir dir;
  const PointCloud cloud = AwkwardCloud(true);
  WritePly(dir / "cloud.ply", cloud, GetParam());
  const PointCloud back = ReadPointCloud(dir / "cloud.ply");
  EXPECT_TRUE(BitIdentical(back.points, cloud.points));
  ASSERT_TRUE(back.has_normals());
  EXPECT_TRUE(BitIdentical(back.normals, cloud.normals));
  EXPECT_FALSE(HasFaces(dir / "cloud.ply"));
}

TEST_P(PlyRoundTrip, CloudWithoutNormalsStaysWithout) {
  r3pm::testing::TempDir dir;
  WritePly(dir / "cloud.ply", AwkwardCloud(false), GetParam());
  const PointCloud back = ReadPointCloud(dir / "cloud.ply");
  EXPECT_EQ(back.size(), 5);
  EXPECT_FALSE(back.has_normals());
}

TEST_P(PlyRoundTrip, RandomMeshReadsBackIdentical) {
  r3pm::testing::TempDir dir;
  Rng rng(7);
  TriangleMesh mesh;
  mesh.vertices.resize(3, 200);
  for (Eigen::Index i = 0; i < mesh.vertices.size(); ++i)
    mesh.vertices.data()[i] = static_cast<float>(rng.Uniform(-10.0, 10.0));
  mesh.faces.resize(3, 300);
  for (Eigen::Index i = 0; i < mesh.faces.size(); ++i)
    mesh.faces.data()[i] = static_cast<int>(rng.UniformInt(0, 199));
  WritePly(dir / "mesh.ply", mesh, GetParam());
  EXPECT_TRUE(HasFaces(dir / "mesh.ply"));
  const TriangleMesh back = ReadMesh(dir / "mesh.ply");
  EXPECT_TRUE(BitIdentical(back.vertices, mesh.vertices));
  EXPECT_EQ(back.faces, mesh.faces);
}

TEST_P(PlyRoundTrip, PointsWithScalarAndColoursReadBackAndDeclareTheirProperties) {
  r3pm::testing::TempDir dir;
  const PointCloud cloud = AwkwardCloud(false);
  PlyPointExtras extras;
  extras.scalar_name = "deviation";
  extras.scalar = {0.25f, -0.5f, std::numeric_limits<float>::quiet_NaN(), 1e-7f, 3.0f};
  extras.colours = {{255, 0, 0}, {0, 0, 255}, {128, 128, 128}, {255, 255, 255}, {1, 2, 3}};
  WritePly(dir / "deviations.ply", cloud.points, extras, GetParam());
  const PointCloud back = ReadPointCloud(dir / "deviations.ply");
  EXPECT_TRUE(BitIdentical(back.points, cloud.points));
  std::ifstream in(dir / "deviations.ply", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = bytes.find("end_header\n");
  ASSERT_NE(at, std::string::npos);
  EXPECT_THAT(bytes.substr(0, at),
              HasSubstr("property float z\nproperty float deviation\nproperty uchar red\n"
                        "property uchar green\nproperty uchar blue\n"));
  if (GetParam() == PlyEncoding::kBinaryLittleEndian) {
    const std::size_t record = 4 * sizeof(float) + 3;
    ASSERT_EQ(bytes.size() - at - std::string("end_header\n").size(), 5 * record);
    float deviation = 0;
    const std::size_t second = at + std::string("end_header\n").size() + record;
    std::memcpy(&deviation, bytes.data() + second + 3 * sizeof(float), sizeof(float));
    EXPECT_EQ(deviation, -0.5f);
    EXPECT_EQ(static_cast<unsigned char>(bytes[second + 4 * sizeof(float) + 2]), 255u);
  }
}

INSTANTIATE_TEST_SUITE_P(Encodings, PlyRoundTrip,
                         ::testing::Values(PlyEncoding::kBinaryLittleEndian, PlyEncoding::kAscii),
                         [](const auto& param_info) {
                           return param_info.param == PlyEncoding::kAscii ? "Ascii" : "Binary";
                         });

TEST(PlyWriter, WritesBinaryLittleEndianFloatLayout) {
  r3pm::testing::TempDir dir;
  PointCloud cloud;
  cloud.points = Eigen::Matrix3Xf::Constant(3, 2, 1.5f);
  WritePly(dir / "two.ply", cloud);
  std::ifstream in(dir / "two.ply", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string header_end = "end_header\n";
  const auto at = bytes.find(header_end);
  ASSERT_NE(at, std::string::npos);
  EXPECT_THAT(bytes.substr(0, at), HasSubstr("format binary_little_endian 1.0\n"));
  EXPECT_THAT(bytes.substr(0, at), HasSubstr("property float x\n"));
  EXPECT_EQ(bytes.size() - at - header_end.size(), 2u * 3u * sizeof(float));
}

TEST(PlyWriter, RejectsNormalCountMismatch) {
  r3pm::testing::TempDir dir;
  PointCloud cloud = AwkwardCloud(false);
  cloud.normals = Eigen::Matrix3Xf::Zero(3, 2);
  const Error error = testing::CaughtError([&] { WritePly(dir / "bad.ply", cloud); });
  EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(error.what(), HasSubstr("bad.ply"));
  EXPECT_THAT(error.what(), HasSubstr("5 points with 2 normals"));
}

TEST(PlyWriter, RejectsFaceIndexOutOfRange) {
  r3pm::testing::TempDir dir;
  TriangleMesh mesh;
  mesh.vertices = Eigen::Matrix3Xf::Zero(3, 3);
  mesh.faces = Eigen::Matrix3Xi::Zero(3, 1);
  mesh.faces(2, 0) = 3;
  const Error error = testing::CaughtError([&] { WritePly(dir / "bad.ply", mesh); });
  EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(error.what(), HasSubstr("refers to vertex 3 of 3"));
}

TEST(PlyWriter, RejectsExtrasOfTheWrongLengthOrName) {
  r3pm::testing::TempDir dir;
  const PointCloud cloud = AwkwardCloud(false);
  PlyPointExtras extras;
  extras.scalar_name = "deviation";
  extras.scalar = {1.0f, 2.0f};
  Error error = testing::CaughtError([&] { WritePly(dir / "bad.ply", cloud.points, extras); });
  EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(error.what(), HasSubstr("5 points with 2 values of 'deviation'"));
  extras.scalar.assign(5, 0.0f);
  extras.scalar_name = "dev iation";
  error = testing::CaughtError([&] { WritePly(dir / "bad.ply", cloud.points, extras); });
  EXPECT_THAT(error.what(), HasSubstr("not 'dev iation'"));
  extras.scalar.clear();
  extras.colours.assign(4, {0, 0, 0});
  error = testing::CaughtError([&] { WritePly(dir / "bad.ply", cloud.points, extras); });
  EXPECT_THAT(error.what(), HasSubstr("5 points with 4 colours"));
}

TEST(PlyWriter, RejectsMissingFolder) {
  r3pm::testing::TempDir dir;
  const Error error =
      testing::CaughtError([&] { WritePly(dir / "no_such_dir" / "x.ply", AwkwardCloud(false)); });
  EXPECT_EQ(error.code(), ErrorCode::kNotFound);
  EXPECT_THAT(error.what(), HasSubstr("no_such_dir"));
}

}  // namespace
}  // namespace r3pm
