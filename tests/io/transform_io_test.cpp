#include "r3pm/io/transform_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>

#include "r3pm/common/error.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

TEST(TransformIoTest, RoundTripsExactly) {
  testing::TempDir dir;
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  t.topRightCorner<3, 1>() << 1.0 / 3.0, -2.5e-7, 1e6;
  WriteTransform(dir / "t.txt", t, "a pose");
  EXPECT_EQ(ReadTransform(dir / "t.txt"), t);
}

TEST(TransformIoTest, RejectsBadFilesByName) {
  testing::TempDir dir;
  std::ofstream(dir / "short.txt") << "1 0 0 0\n0 1 0 0\n";
  EXPECT_THAT([&] { ReadTransform(dir / "short.txt"); },
              ::testing::ThrowsMessage<Error>(AllOf(HasSubstr("short.txt"), HasSubstr("found 8"))));
  std::ofstream(dir / "word.txt") << "1 0 0 0\n0 1 0 x\n0 0 1 0\n0 0 0 1\n";
  EXPECT_THAT([&] { ReadTransform(dir / "word.txt"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("'x'")));
  std::ofstream(dir / "nan.txt") << "1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  EXPECT_THAT([&] { ReadTransform(dir / "nan.txt"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("non-finite")));
  std::ofstream(dir / "row.txt") << "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n";
  EXPECT_THAT([&] { ReadTransform(dir / "row.txt"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("0 0 0 1")));
  EXPECT_THAT([&] { ReadTransform(dir / "absent.txt"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("absent.txt")));
}

}  // namespace
}  // namespace r3pm
