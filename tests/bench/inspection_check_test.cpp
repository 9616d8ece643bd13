// r3pm-bench's inspection check on one small case: a good part and its twin
// with a shifted face, scanned, registered through the Registrar and inspected.

#include "bench/inspection_check.h"

#include <gtest/gtest.h>

#include <string>

#include "r3pm/common/error.h"
#include "r3pm/pipeline/model_loading.h"

namespace r3pm::bench {
namespace {

TEST(InspectionCheck, AShiftedFaceIsOutOfToleranceAndTheGoodPartIsNot) {
  const LoadedModel model = LoadModelOrDefault(R3PM_DEFAULT_MODEL, true);
  const Registrar registrar(model.net);
  InspectionCheckSettings settings;
  settings.defects = {PartDefect::kNone, PartDefect::kShiftedFace};
  settings.parts = 1;
  settings.views = 2;
  settings.image_width = 320;
  settings.image_height = 240;
  const InspectionCheckReport report = RunInspectionCheck(settings, registrar, model.net.get());
  ASSERT_EQ(report.cases.size(), 2u);
  ASSERT_EQ(report.defects.size(), 2u);
  const InspectionCase& good = report.cases[0];
  const InspectionCase& shifted = report.cases[1];
  EXPECT_EQ(good.defect, PartDefect::kNone);
  EXPECT_EQ(shifted.defect, PartDefect::kShiftedFace);
  EXPECT_EQ(good.seed, shifted.seed);  // the same part, with and without the defect
  for (const InspectionCase& c : report.cases) {
    EXPECT_TRUE(c.error.empty()) << c.error;
    EXPECT_FALSE(c.verdict.empty());
    EXPECT_GT(c.points, 10000);
    EXPECT_GT(c.coverage, 0.2);
    // The registration's pose depends on its wall-clock budget; the inspection
    // at the true pose does not.
    EXPECT_TRUE(c.truth_pass) << ToString(c.defect) << ": " << c.truth_other_out;
    EXPECT_LT(c.truth_other_out, 0.005);
  }
  EXPECT_EQ(good.defect_points, 0);
  EXPECT_EQ(good.border_points, 0);
  EXPECT_GT(shifted.defect_points, 200);  // the pad's top, seen from above
  EXPECT_GT(shifted.truth_defect_out, 0.97);
  EXPECT_EQ(report.truth_passed, 2);

  const std::string markdown = ToMarkdown(report, settings, "r3pm-bench --protocol inspection");
  EXPECT_NE(markdown.find("| shifted_face | 9000000 | pad top face"), std::string::npos);
  const auto json = ToJson(report, settings, "r3pm-bench --protocol inspection");
  EXPECT_EQ(json["protocol"], "inspection");
  EXPECT_EQ(json["per_case"].size(), 2u);
  EXPECT_EQ(json["truth_passed"], 2);
}

TEST(InspectionCheck, BadSettingsAreRefused) {
  const Registrar registrar(nullptr);
  InspectionCheckSettings settings;
  settings.defects.clear();
  EXPECT_THROW(RunInspectionCheck(settings, registrar, nullptr), Error);
  settings = {};
  settings.min_defect_out = 1.5;
  EXPECT_THROW(RunInspectionCheck(settings, registrar, nullptr), Error);
  settings = {};
  settings.part.zone_depth = -1;
  EXPECT_THROW(RunInspectionCheck(settings, registrar, nullptr), Error);
}

}  // namespace
}  // namespace r3pm::bench
