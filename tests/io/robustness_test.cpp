// Cut and corrupted files must end in an r3pm::Error (or a successful read),
// never in a crash, a hang, another exception type or a huge allocation.
// Run under the address/undefined sanitizers too.

#include <gtest/gtest.h>

#include "io_test_support.h"
#include "r3pm/common/random.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::AppendScalar;

struct Fixture {
  std::string name;
  std::string bytes;
};

std::vector<Fixture> ValidFixtures() {
  std::vector<Fixture> fixtures;
  const auto cube = testing::MakeQuadCube();

  std::string ply =
      "ply\nformat binary_big_endian 1.0\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nelement face 6\n"
      "property list uchar int vertex_indices\nelement range_grid 4\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (const auto& c : cube.corners)
    for (float v : c) AppendScalar(ply, v, true);
  for (const auto& q : cube.quads) {
    AppendScalar(ply, std::uint8_t{4}, true);
    for (int i : q) AppendScalar(ply, std::int32_t{i}, true);
  }
  for (int i = 0; i < 4; ++i) {
    AppendScalar(ply, std::uint8_t{1}, true);
    AppendScalar(ply, std::int32_t{i}, true);
  }
  fixtures.push_back({"cube.ply", ply});

  std::string ascii_ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  fixtures.push_back({"tri.ply", ascii_ply});

  std::string soa;
  for (int axis = 0; axis < 3; ++axis)
    for (const auto& c : cube.corners) AppendScalar(soa, c[axis]);
  const std::string lzf = testing::LzfCompressForTest(soa);
  std::string pcd =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 8\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 8\nDATA binary_compressed\n";
  AppendScalar(pcd, static_cast<std::uint32_t>(lzf.size()));
  AppendScalar(pcd, static_cast<std::uint32_t>(soa.size()));
  fixtures.push_back({"cube.pcd", pcd + lzf});

  std::string stl(80, ' ');
  AppendScalar(stl, std::uint32_t{2});
  for (int t = 0; t < 2; ++t) {
    for (int k = 0; k < 12; ++k) AppendScalar(stl, 0.5f * static_cast<float>(k + t));
    AppendScalar(stl, std::uint16_t{0});
  }
  fixtures.push_back({"two.stl", stl});
  fixtures.push_back({"cube.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"});
  fixtures.push_back({"cube.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf -3 -2 -1\n"});
  fixtures.push_back({"pts.csv", "x,y,z\n1,2,3\n4,5,6\n"});
  return fixtures;
}

// Reads as a cloud and, if that works and the format has faces, as a mesh.
void ReadEitherWay(const std::filesystem::path& path) {
  try {
    ReadPointCloud(path);
    if (HasFaces(path)) ReadMesh(path);
  } catch (const Error&) {
    // expected for most broken inputs
  }
}

TEST(Robustness, EveryTruncationFailsCleanly) {
  r3pm::testing::TempDir dir;
  for (const Fixture& fixture : ValidFixtures()) {
    const auto path = dir / fixture.name;
    testing::WriteFile(path, fixture.bytes);
    ASSERT_NO_THROW(ReadPointCloud(path)) << fixture.name;  // the intact file is valid
    for (std::size_t length = 0; length < fixture.bytes.size(); ++length) {
      // A fresh name each time: truncating an existing file is far slower on some filesystems.
      const auto cut = dir / ("cut" + std::to_string(length) + "_" + fixture.name);
      testing::WriteFile(cut, fixture.bytes.substr(0, length));
      SCOPED_TRACE(fixture.name + " cut to " + std::to_string(length) + " bytes");
      EXPECT_NO_FATAL_FAILURE(ReadEitherWay(cut));
    }
  }
}

TEST(Robustness, RandomByteCorruptionFailsCleanly) {
  r3pm::testing::TempDir dir;
  Rng rng(2024);
  for (const Fixture& fixture : ValidFixtures()) {
    for (int trial = 0; trial < 100; ++trial) {
      const auto path = dir / ("trial" + std::to_string(trial) + "_" + fixture.name);
      std::string bytes = fixture.bytes;
      const int flips = 1 + static_cast<int>(rng.UniformInt(0, 3));
      for (int f = 0; f < flips; ++f) {
        const auto at = static_cast<std::size_t>(rng.UniformInt(0, bytes.size() - 1));
        bytes[at] = static_cast<char>(rng.UniformInt(0, 255));
      }
      testing::WriteFile(path, bytes);
      SCOPED_TRACE(fixture.name + " trial " + std::to_string(trial));
      EXPECT_NO_FATAL_FAILURE(ReadEitherWay(path));
    }
  }
}

}  // namespace
}  // namespace r3pm
