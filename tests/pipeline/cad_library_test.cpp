#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/pipeline_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/io/cloud_io.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

TEST(CadLibraryTest, LoadsADirectoryAndReportsBadFilesByName) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  WritePly(dir / "peg.ply", GenerateCranfieldPart(CranfieldPart::kRoundPeg, 32));
  std::ofstream(dir / "broken.stl") << "solid nothing\nendsolid\n";
  std::ofstream(dir / "notes.txt") << "not a CAD file\n";
  std::ofstream(dir / "units.txt") << "# unit of every file here\nmm\n";
  const CadLibrary library = CadLibrary::LoadDirectory(dir.path(), testing::SeededNet().get(),
                                                       testing::SmallLibrarySettings());
  EXPECT_EQ(library.ids(), (std::vector<std::string>{"flange", "peg"}));
  ASSERT_EQ(library.problems().size(), 1u);
  EXPECT_EQ(library.problems()[0].file.filename(), "broken.stl");
  const CadModel& flange = library.Get("flange");
  EXPECT_EQ(flange.network_points.cols(), 256);
  EXPECT_EQ(flange.network_features.rows(), PaperArchitecture().feature_dim());
  EXPECT_EQ(flange.network_features.cols(), 256);
  EXPECT_NEAR(flange.network_points.colwise().norm().maxCoeff(), 1.0, 0.05);
  EXPECT_NE(flange.fine_target, nullptr);
  EXPECT_EQ(flange.unit, LengthUnit::kMillimetre);
}

TEST(CadLibraryTest, UnknownIdNamesIt) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  const CadLibrary library = CadLibrary::LoadDirectory(dir.path(), nullptr, testing::SmallLibrarySettings());
  EXPECT_EQ(library.Find("gear"), nullptr);
  try {
    library.Get("gear");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_THAT(e.what(), HasSubstr("'gear'"));
    EXPECT_THAT(e.what(), HasSubstr("flange"));
  }
}

TEST(CadLibraryTest, DuplicateIdsAreReported) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  WritePly(dir / "flange.stl.ply", testing::FlangeMesh());  // different stem: fine
  PointCloud cloud = SampleSurfaceUniform(testing::FlangeMesh(), 500, 1);
  WritePly(dir / "flange.pcd.ply", cloud);
  std::filesystem::copy_file(dir / "flange.ply", dir / "flange.PLY");
  const CadLibrary library = CadLibrary::LoadDirectory(dir.path(), nullptr, testing::SmallLibrarySettings());
  bool duplicate_reported = false;
  for (const auto& p : library.problems()) duplicate_reported |= p.reason.find("duplicate CAD id 'flange'") != std::string::npos;
  EXPECT_TRUE(duplicate_reported);
}

TEST(CadLibraryTest, MissingOrEmptyDirectoryThrows) {
  EXPECT_THROW(CadLibrary::LoadDirectory("/nonexistent/r3pm/cad", nullptr), Error);
  testing::TempDir dir;
  EXPECT_THAT([&] { CadLibrary::LoadDirectory(dir.path(), nullptr); },
              ::testing::ThrowsMessage<Error>(HasSubstr("no CAD files")));
}

TEST(CadLibraryTest, BadUnitsFileIsAnError) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  std::ofstream(dir / "units.txt") << "furlong\n";
  EXPECT_THAT([&] { CadLibrary::LoadDirectory(dir.path(), nullptr); },
              ::testing::ThrowsMessage<Error>(HasSubstr("furlong")));
}

TEST(UnitsTest, ConversionFactors) {
  EXPECT_DOUBLE_EQ(UnitScale(LengthUnit::kMetre, LengthUnit::kMillimetre), 1000.0);
  EXPECT_DOUBLE_EQ(UnitScale(LengthUnit::kInch, LengthUnit::kMillimetre), 25.4);
  EXPECT_EQ(LengthUnitFromString("MM"), LengthUnit::kMillimetre);
  EXPECT_THROW(LengthUnitFromString("yard"), Error);
}

}  // namespace
}  // namespace r3pm
