#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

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

TEST(CadLibraryTest, BundledPartsReportTheirVerifiedSymmetries) {
  // The bundled library, loaded as the service loads it (default settings).
  const CadLibrary library = CadLibrary::LoadDirectory(R3PM_DEFAULT_CAD_DIR, nullptr);
  const auto rotations = [&](const std::string& id) {
    return library.Get(id).symmetry.transforms.size();
  };
  const auto turned = [&](const std::string& id) {
    return library.Get(id).symmetry.revolution_axis.has_value();
  };
  EXPECT_EQ(rotations("angle_bracket"), 1u);  // no symmetry
  EXPECT_FALSE(turned("angle_bracket"));
  EXPECT_EQ(rotations("flange"), 6u);  // six bolt holes on a one-sided flange: C6
  EXPECT_FALSE(turned("flange")) << "the holes break the turns";
  ASSERT_TRUE(turned("shaft"));  // a plain round bar, chamfered at both ends
  EXPECT_EQ(rotations("shaft"), 2u) << "and it may be turned end for end";
  // The axis is in CAD coordinates: the bar's long direction.
  const CadModel& shaft = library.Get("shaft");
  const Eigen::Vector3f extent =
      shaft.evaluation_points.rowwise().maxCoeff() - shaft.evaluation_points.rowwise().minCoeff();
  Eigen::Index longest = 0;
  extent.maxCoeff(&longest);
  EXPECT_GT(std::abs((*shaft.symmetry.revolution_axis)(longest)), 0.999);
  // Every reported map keeps the CAD's own dense evaluation cloud on itself to
  // within the service's default inlier distance (1 % of the diagonal) on
  // average: registrations that differ by it are not told apart. A map that is
  // no symmetry (the bracket's half turn) moves it much further.
  const auto mean_displacement = [](const CadModel& cad, const Eigen::Matrix4d& t) {
    const Points moved = (t.topLeftCorner<3, 3>().cast<float>() * cad.evaluation_points).colwise() +
                         t.topRightCorner<3, 1>().cast<float>();
    double sum = 0;
    for (Eigen::Index i = 0; i < moved.cols(); i += 16)
      sum += std::sqrt(cad.evaluation_tree.Nearest(moved.col(i)).squared_distance);
    return sum / static_cast<double>((moved.cols() + 15) / 16) / cad.bounding_box_diagonal;
  };
  for (const std::string& id : library.ids()) {
    const CadModel& cad = library.Get(id);
    for (const Eigen::Matrix4d& t : cad.symmetry.transforms)
      EXPECT_LT(mean_displacement(cad, t), 0.01) << id;
  }
  const CadModel& bracket = library.Get("angle_bracket");
  const Eigen::Vector3d centre = bracket.evaluation_points.rowwise().mean().cast<double>();
  Eigen::Matrix4d half_turn = Eigen::Matrix4d::Identity();
  half_turn.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  half_turn.topRightCorner<3, 1>() = centre - half_turn.topLeftCorner<3, 3>() * centre;
  EXPECT_GT(mean_displacement(bracket, half_turn), 0.03);
}

TEST(CadLibraryTest, TessellationSlackIsWhatFindsTheBundledFlangesSixFoldAxis) {
  // The bundled flange's mesh is only nearly six-fold; judged on its sample as
  // it is, the turns fail, with the library's slack they pass.
  const CadLibrary library = CadLibrary::LoadDirectory(R3PM_DEFAULT_CAD_DIR, nullptr);
  const CadModel& flange = library.Get("flange");
  const Points sample =
      flange.normalization.Inverse().Apply(flange.fine_points);  // CAD units, as the library saw it
  const uint64_t seed = CadLibrarySettings{}.seed;
  EXPECT_EQ(FindSelfSymmetries(sample, {.seed = seed}).transforms.size(), 1u);
  EXPECT_EQ(FindSelfSymmetries(sample, {.size_slack = 0.002, .seed = seed}).transforms.size(), 6u);
  EXPECT_THROW(FindSelfSymmetries(sample, {.size_slack = 0.06, .seed = seed}), Error);
}

TEST(CadLibraryTest, FaceDirectionsComeFromFacetsForMeshesAndAreFittedForClouds) {
  // A cube: three face directions either way. The cloud's own normals are
  // not trusted (here they are not even unit): its directions are fitted.
  TriangleMesh cube;
  cube.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i)
    cube.vertices.col(i) << (i & 1) * 20.0, ((i >> 1) & 1) * 20.0, ((i >> 2) & 1) * 20.0;
  cube.faces.resize(3, 12);
  cube.faces << 0, 0, 4, 4, 0, 0, 2, 2, 0, 0, 1, 1,  //
      2, 3, 5, 7, 1, 5, 3, 7, 4, 6, 3, 7,            //
      3, 1, 7, 6, 5, 4, 7, 6, 6, 2, 7, 5;
  const auto from_mesh =
      CadLibrary::BuildModel("cube", cube, nullptr, testing::SmallLibrarySettings());
  PointCloud cloud = SampleSurfaceUniform(cube, 4096, 1);
  cloud.normals *= 2.0f;
  const auto from_cloud =
      CadLibrary::BuildModel("cube", cloud, 0, nullptr, testing::SmallLibrarySettings());
  for (const auto* model : {from_mesh.get(), from_cloud.get()}) {
    ASSERT_EQ(model->face_directions.size(), 3u);
    for (const FaceDirection& f : model->face_directions) {
      EXPECT_GT(f.direction.cwiseAbs().maxCoeff(),
                std::cos(2.0 * std::numbers::pi / 180.0));  // an axis
      // Exact facet normals put every point on its face; a fitted normal near
      // an edge straddles two faces and counts for neither.
      if (model == from_mesh.get())
        EXPECT_NEAR(f.share, 1.0 / 3.0, 0.05);
      else
        EXPECT_GT(f.share, 0.1);
    }
  }
}

TEST(CadLibraryTest, UnknownIdNamesIt) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  const CadLibrary library =
      CadLibrary::LoadDirectory(dir.path(), nullptr, testing::SmallLibrarySettings());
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

TEST(CadLibraryTest, UnknownIdMessageStaysShortForALongIdAndALargeLibrary) {
  testing::TempDir dir;
  WritePly(dir / "flange.ply", testing::FlangeMesh());
  CadLibrary library =
      CadLibrary::LoadDirectory(dir.path(), nullptr, testing::SmallLibrarySettings());
  const CadModel& flange = library.Get("flange");
  for (int i = 0; i < 30; ++i) {
    auto copy = std::make_shared<CadModel>(flange);
    copy->id = "part_" + std::to_string(100 + i);
    library.Add(copy);
  }
  try {
    library.Get(std::string(9000, 'x'));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_LT(std::string(e.what()).size(), 600u) << e.what();
    EXPECT_THAT(e.what(), HasSubstr("(9000 characters)"));
    EXPECT_THAT(e.what(), HasSubstr("and 11 more"));  // 31 loaded, 20 listed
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
  const CadLibrary library =
      CadLibrary::LoadDirectory(dir.path(), nullptr, testing::SmallLibrarySettings());
  bool duplicate_reported = false;
  for (const auto& p : library.problems())
    duplicate_reported |= p.reason.find("duplicate CAD id 'flange'") != std::string::npos;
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
