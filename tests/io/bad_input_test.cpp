// Every way a file can be wrong gets the right ErrorCode and a message that
// names the file and says what is wrong.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <limits>

#include "io_test_support.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::AppendScalar;
using ::testing::HasSubstr;
using testing::WriteFile;

class BadInput : public ::testing::Test {
 protected:
  // Writes `bytes` to `name`, reads it with `read`, and checks the error.
  void ExpectRejected(const std::string& name, const std::string& bytes, ErrorCode code,
                      const std::string& reason, bool as_mesh = false) {
    const auto path = dir_ / name;
    WriteFile(path, bytes);
    const Error error = testing::CaughtError([&] {
      if (as_mesh)
        ReadMesh(path);
      else
        ReadPointCloud(path);
    });
    EXPECT_EQ(error.code(), code) << ToString(error.code()) << ": " << error.what();
    EXPECT_THAT(error.what(), HasSubstr(name));
    EXPECT_THAT(error.what(), HasSubstr(reason));
  }

  r3pm::testing::TempDir dir_;
};

const std::string kPlyXyzHeader =
    "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
    "property float y\nproperty float z\nend_header\n";

std::string PcdHeader(const std::string& data, int points) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
         std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(points) + "\nDATA " + data + "\n";
}

TEST_F(BadInput, MissingFileIsNotFound) {
  const auto path = dir_ / "absent_scan.ply";
  const Error error = testing::CaughtError([&] { ReadPointCloud(path); });
  EXPECT_EQ(error.code(), ErrorCode::kNotFound);
  EXPECT_THAT(error.what(), HasSubstr("absent_scan.ply: file not found"));
  EXPECT_EQ(testing::CaughtError([&] { HasFaces(path); }).code(), ErrorCode::kNotFound);
  EXPECT_EQ(testing::CaughtError([&] { ReadMesh(path); }).code(), ErrorCode::kNotFound);
}

TEST_F(BadInput, DevicesAndFifosAreRefusedBeforeAnyRead) {
  // /dev/zero under a cloud's name would be read without end.
  for (const char* name : {"zero.ply", "zero.xyz", "zero.stl"}) {
    const auto link = dir_ / name;
    std::filesystem::create_symlink("/dev/zero", link);
    const Error error = testing::CaughtError([&] {
      if (std::string(name).ends_with(".stl"))
        ReadMesh(link);
      else
        ReadPointCloud(link);
    });
    EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument) << error.what();
    EXPECT_THAT(error.what(), HasSubstr("not a regular file"));
  }
  const auto fifo = dir_ / "fifo.pcd";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  const Error error = testing::CaughtError([&] { ReadPointCloud(fifo); });
  EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument) << error.what();
  EXPECT_THAT(error.what(), HasSubstr("fifo.pcd"));
}

TEST_F(BadInput, UnknownExtensionListsSupportedOnes) {
  ExpectRejected("scan.vtk", "whatever", ErrorCode::kUnsupported, "unknown extension '.vtk'");
  ExpectRejected("scan.vtk", "whatever", ErrorCode::kUnsupported, ".ply .pcd .xyz");
}

TEST_F(BadInput, ReadMeshOfCloudFormatIsUnsupported) {
  ExpectRejected("points.xyz", "1 2 3\n", ErrorCode::kUnsupported, "not a mesh", true);
}

TEST_F(BadInput, TruncatedBinaryPlySaysExpectedAndGotBytes) {
  std::string bytes = kPlyXyzHeader;
  for (int i = 0; i < 10; ++i) AppendScalar(bytes, 1.0f);  // 4 vertices need 12 floats
  ExpectRejected("short.ply", bytes, ErrorCode::kDataLoss,
                 "need at least 48 bytes of data, but the file has only 40 bytes");
}

TEST_F(BadInput, TruncatedFaceListSaysWhichRecord) {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) AppendScalar(bytes, 0.5f);
  AppendScalar(bytes, std::uint8_t{3});
  for (int i = 0; i < 3; ++i) AppendScalar(bytes, std::int32_t{i});
  AppendScalar(bytes, std::uint8_t{3});
  AppendScalar(bytes, std::int32_t{0});
  ExpectRejected("cut_faces.ply", bytes, ErrorCode::kDataLoss,
                 "element 'face' record 1 of 2: data ends after");
}

TEST_F(BadInput, TruncatedAsciiPlySaysLine) {
  ExpectRejected("short_ascii.ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n1.000 2.000 3.000\n4.000 5.000 6.000\n7.0 8.0",
                 ErrorCode::kDataLoss, "record 2 of 3: data ends at line 10");
  // Too short for the declared count at all: caught before parsing.
  ExpectRejected("tiny_ascii.ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n1 2 3\n4 5",
                 ErrorCode::kDataLoss,
                 "need at least 18 characters of data, but the file has only 9");
}

TEST_F(BadInput, HugeDeclaredCountIsRejectedBeforeAllocating) {
  std::string header = kPlyXyzHeader;
  header.replace(header.find("vertex 4"), 8, "vertex 4000000000000");
  ExpectRejected("huge.ply", header + "0123456789", ErrorCode::kDataLoss,
                 "declares 4000000000000 records");
  ExpectRejected("huge.pcd", PcdHeader("binary", 2000000000) + "0123456789", ErrorCode::kDataLoss,
                 "need 24000000000 bytes, got 10");
  ExpectRejected("huge.off", "OFF\n2000000000 1 0\n0 0 0\n", ErrorCode::kDataLoss,
                 "more than the 6 remaining bytes can hold");
}

TEST_F(BadInput, GarbageHeadersAreInvalid) {
  ExpectRejected("garbage.ply", std::string("\x89PNG\r\n\x1a\n", 8), ErrorCode::kInvalidArgument,
                 "not a PLY file");
  ExpectRejected("keyword.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nbogus line\n"
                 "end_header\n",
                 ErrorCode::kInvalidArgument, "line 5: unknown keyword 'bogus'");
  ExpectRejected("type.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
                 ErrorCode::kInvalidArgument, "unknown property type 'float128'");
  ExpectRejected("noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\n", ErrorCode::kDataLoss,
                 "no end_header");
  ExpectRejected("format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n",
                 ErrorCode::kUnsupported, "binary_middle_endian");
  ExpectRejected("garbage.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\n",
                 ErrorCode::kInvalidArgument, "SIZE has 2 values for 3 fields");
  ExpectRejected("nodata.pcd", "VERSION 0.7\nFIELDS x y z\n", ErrorCode::kDataLoss, "no DATA line");
  ExpectRejected("noz.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n",
                 ErrorCode::kInvalidArgument, "no field 'z'");
  ExpectRejected("garbage.off", "PLY\n1 2 3\n", ErrorCode::kInvalidArgument, "not an OFF file");
}

TEST_F(BadInput, NoVerticesIsInvalid) {
  ExpectRejected("empty.xyz", "", ErrorCode::kInvalidArgument, "no vertices");
  ExpectRejected("header_only.csv", "x,y,z\n", ErrorCode::kInvalidArgument, "no vertices");
  ExpectRejected("empty.ply",
                 "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n",
                 ErrorCode::kInvalidArgument, "no vertices");
  ExpectRejected("empty.pcd", PcdHeader("ascii", 0), ErrorCode::kInvalidArgument, "no vertices");
  ExpectRejected("empty.stl", "solid empty\nendsolid empty\n", ErrorCode::kInvalidArgument,
                 "no vertices");
}

TEST_F(BadInput, FaceIndexOutOfRangeIsInvalid) {
  ExpectRejected("range.ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
                 ErrorCode::kInvalidArgument, "vertex index 3 out of range (3 vertices)");
  ExpectRejected("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ErrorCode::kInvalidArgument,
                 "line 4: face index 4 out of range");
  ExpectRejected("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ErrorCode::kInvalidArgument,
                 "face index 0");
  ExpectRejected("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n",
                 ErrorCode::kInvalidArgument, "face index -1 out of range");
}

TEST_F(BadInput, NonFiniteMeshVertexIsInvalidButCloudKeepsIt) {
  const std::string obj = "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n";
  ExpectRejected("nan.obj", obj, ErrorCode::kInvalidArgument, "vertex 1 is not finite", true);
  EXPECT_EQ(ReadPointCloud(dir_ / "nan.obj").size(), 3);

  std::string stl(80, ' ');
  AppendScalar(stl, std::uint32_t{1});
  for (int k = 0; k < 3; ++k) AppendScalar(stl, 0.0f);
  for (int k = 0; k < 9; ++k)
    AppendScalar(stl, k == 4 ? std::numeric_limits<float>::infinity() : 1.0f * k);
  AppendScalar(stl, std::uint16_t{0});
  ExpectRejected("inf.stl", stl, ErrorCode::kInvalidArgument, "is not finite (3, inf, 5)", true);
}

TEST_F(BadInput, MeshWithoutFacesIsInvalidForReadMesh) {
  ExpectRejected("cloud.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n1 2 3\n",
                 ErrorCode::kInvalidArgument, "has no faces", true);
}

TEST_F(BadInput, TextLineWithWrongCountNamesTheLine) {
  ExpectRejected("ragged.xyz", "1 2 3\n4 5 6\n7 8\n", ErrorCode::kInvalidArgument,
                 "line 3 has 2 numbers, expected 3 as on line 1");
  ExpectRejected("five.txt", "1 2 3 4 5\n", ErrorCode::kInvalidArgument,
                 "line 1 has 5 numbers; expected 3");
  ExpectRejected("word.csv", "1,2,3\n4,five,6\n", ErrorCode::kInvalidArgument,
                 "line 2: 'five' is not a number");
}

TEST_F(BadInput, TruncatedPcdDataSaysExpectedAndGot) {
  std::string binary = PcdHeader("binary", 3);
  for (int i = 0; i < 7; ++i) AppendScalar(binary, 1.0f);
  ExpectRejected("short.pcd", binary, ErrorCode::kDataLoss, "need 36 bytes, got 28");
  ExpectRejected("short_ascii.pcd", PcdHeader("ascii", 3) + "1.000 2.000 3.000\n4.0 5.0 6.0\n",
                 ErrorCode::kDataLoss, "expected 3 point lines, got 2");
  ExpectRejected("tiny_ascii.pcd", PcdHeader("ascii", 3) + "1 2 3\n4 5 6\n", ErrorCode::kDataLoss,
                 "3 points declared but only 12 characters");
  ExpectRejected("ragged.pcd", PcdHeader("ascii", 2) + "1.000 2.000 3.000\n4.000 5.000\n",
                 ErrorCode::kInvalidArgument, "has 2 values, expected 3");

  std::string compressed = PcdHeader("binary_compressed", 2);
  AppendScalar(compressed, std::uint32_t{100});
  AppendScalar(compressed, std::uint32_t{24});
  compressed += "abc";
  ExpectRejected("cut.pcd", compressed, ErrorCode::kDataLoss,
                 "expected 100 compressed bytes, got 3");

  std::string corrupt = PcdHeader("binary_compressed", 2);
  const std::string stream = {0, 'a', static_cast<char>((7 << 5) | 31), 20, static_cast<char>(255)};
  AppendScalar(corrupt, static_cast<std::uint32_t>(stream.size()));
  AppendScalar(corrupt, std::uint32_t{24});
  corrupt += stream;
  ExpectRejected("corrupt.pcd", corrupt, ErrorCode::kDataLoss, "back-reference before the start");
}

TEST_F(BadInput, TruncatedMeshFilesAreDataLoss) {
  std::string stl(80, ' ');
  AppendScalar(stl, std::uint32_t{2});
  stl.append(60, '\0');
  ExpectRejected("short.stl", stl, ErrorCode::kDataLoss,
                 "declares 2 triangles, expected 184 bytes, got 144");
  ExpectRejected("tiny.stl", "abc", ErrorCode::kDataLoss, "expected at least 84 bytes, got 3");
  ExpectRejected("open.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
                 ErrorCode::kDataLoss, "ends inside a facet");
  ExpectRejected("short.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n", ErrorCode::kDataLoss,
                 "file ends before face 0 of 1");
}

}  // namespace
}  // namespace r3pm
