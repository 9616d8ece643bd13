// The defect generator changes the part only where it says: points of the made
// part's surface lie on the nominal surface in the nominal zone and at least the
// defect's depth from it in the defect zone (exact distances to the nominal mesh).

#include "r3pm/synth/part_defects.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/inspection/surface_distance.h"
#include "r3pm/synth/marching_tetrahedra.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

bool BitEqual(const TriangleMesh& a, const TriangleMesh& b) {
  return a.vertices.cols() == b.vertices.cols() && a.faces.cols() == b.faces.cols() &&
         std::equal(a.vertices.data(), a.vertices.data() + a.vertices.size(), b.vertices.data()) &&
         std::equal(a.faces.data(), a.faces.data() + a.faces.size(), b.faces.data());
}

struct ZoneDistances {
  std::vector<double> nominal, defect;  // |distance| to the nominal surface
  size_t border = 0;
};

ZoneDistances Measure(const DefectivePart& part) {
  const SurfaceDistance nominal(part.nominal);
  const PointCloud sample = SampleSurfaceUniform(part.made, 200000, 5);
  const std::vector<float> d = nominal.Distances(sample.points, 2);
  ZoneDistances out;
  for (Eigen::Index i = 0; i < sample.size(); ++i) {
    const double distance = std::abs(d[static_cast<size_t>(i)]);
    switch (part.zone(sample.points.col(i).cast<double>())) {
      case DefectZone::kNominal:
        out.nominal.push_back(distance);
        break;
      case DefectZone::kDefect:
        out.defect.push_back(distance);
        break;
      case DefectZone::kBorder:
        ++out.border;
        break;
    }
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

class PartDefectsTest : public ::testing::TestWithParam<PartDefect> {};

TEST_P(PartDefectsTest, TheMadePartDeviatesOnlyInItsDefectZone) {
  const PartDefect defect = GetParam();
  for (const uint64_t seed : {11u, 12u}) {
    SCOPED_TRACE(std::string(ToString(defect)) + " seed " + std::to_string(seed));
    const DefectivePart part = MakeDefectivePart(defect, seed);
    EXPECT_EQ(part.defect, defect);
    EXPECT_FALSE(part.description.empty());
    ASSERT_TRUE(IsClosedAndOriented(part.nominal));
    ASSERT_TRUE(IsClosedAndOriented(part.made));
    // The same nominal part whatever the defect.
    if (seed == 11) {
      EXPECT_TRUE(BitEqual(part.nominal, MakeDefectivePart(PartDefect::kNone, seed).nominal));
    }

    const ZoneDistances z = Measure(part);
    ASSERT_GT(z.nominal.size(), 150000u);
    // Away from the defect the made part is the nominal one. The bent tab's foot,
    // moved by less than depth / 5, counts as nominal, and its turned edges are
    // rounded a little differently by the mesher (a fraction of the 0.5 mm cell).
    EXPECT_LT(Quantile(z.nominal, 0.99), 0.01);
    EXPECT_LT(*std::max_element(z.nominal.begin(), z.nominal.end()), 0.2 * 0.5 + 0.15);
    if (defect == PartDefect::kNone) {
      EXPECT_TRUE(z.defect.empty());
      EXPECT_EQ(z.border, 0u);
      EXPECT_LT(*std::max_element(z.nominal.begin(), z.nominal.end()), 1e-4);
      continue;
    }
    EXPECT_DOUBLE_EQ(part.depth, 0.5);
    ASSERT_GT(z.defect.size(), 100u);  // a hole of radius 3 mm has 20 mm² of zone on each face
    EXPECT_GT(*std::min_element(z.defect.begin(), z.defect.end()), part.depth - 0.03);
    EXPECT_LT(z.border, z.nominal.size() / 10);
  }
}

INSTANTIATE_TEST_SUITE_P(Defects, PartDefectsTest,
                         ::testing::Values(PartDefect::kNone, PartDefect::kShiftedFace,
                                           PartDefect::kMissingHole, PartDefect::kBentFlange),
                         [](const auto& p) { return std::string(ToString(p.param)); });

TEST(PartDefects, TheSameSeedGivesTheSameMeshesBitForBit) {
  const DefectivePart a = MakeDefectivePart(PartDefect::kBentFlange, 3);
  const DefectivePart b = MakeDefectivePart(PartDefect::kBentFlange, 3);
  EXPECT_TRUE(BitEqual(a.nominal, b.nominal));
  EXPECT_TRUE(BitEqual(a.made, b.made));
  EXPECT_FALSE(BitEqual(a.nominal, a.made));
  EXPECT_FALSE(BitEqual(a.nominal, MakeDefectivePart(PartDefect::kNone, 4).nominal));
}

TEST(PartDefects, NamesAndBadSettingsAreChecked) {
  for (PartDefect d : {PartDefect::kNone, PartDefect::kShiftedFace, PartDefect::kMissingHole,
                       PartDefect::kBentFlange})
    EXPECT_EQ(PartDefectFromString(ToString(d)), d);
  EXPECT_THROW(PartDefectFromString("dent"), Error);
  PartDefectSettings s;
  s.face_shift = 0;
  try {
    ValidatePartDefectSettings(s);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_THAT(e.what(), HasSubstr("face_shift"));
  }
  s = {};
  s.bend_deg = NAN;
  EXPECT_THROW(ValidatePartDefectSettings(s), Error);
  s = {};
  s.grid_spacing = 0.01;
  EXPECT_THROW(MakeDefectivePart(PartDefect::kNone, 1, s), Error);
}

}  // namespace
}  // namespace r3pm
