#include "r3pm/geometry/translation_vote.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>

#include "r3pm/common/error.h"
#include "support/corner_plates.h"

namespace r3pm {
namespace {

// The corner part; `min_x` keeps only the points past it (a partial view),
// `noise` is the spread of a uniform jitter.
Points Corner(int n, uint64_t seed, float min_x = -1, float noise = 0) {
  return testing::CornerPlates(n, seed, min_x, 3, noise);
}

TEST(VoteTranslations, FindsTheShiftOfAPartialNoisyView) {
  const Points target = Corner(2048, 1);
  const Eigen::Vector3f shift(0.9f, -0.3f, 0.2f);
  const Points source =
      Corner(400, 2, 1.0f, 0.01f).colwise() - shift;  // other points than the target's
  const std::vector<TranslationPeak> peaks = VoteTranslations(source, target);
  ASSERT_FALSE(peaks.empty());
  EXPECT_LT((peaks[0].translation - shift).norm(), 0.02) << peaks[0].translation.transpose();
  for (size_t i = 1; i < peaks.size(); ++i) EXPECT_LE(peaks[i].votes, peaks[i - 1].votes);
}

TEST(VoteTranslations, FindsEveryPlacementAndIsDeterministic) {
  // The part twice, 5 apart: both placements are peaks, far ahead of the rest.
  const Points one = Corner(1024, 3);
  Points target(3, 2048);
  target << one, one.colwise() + Eigen::Vector3f(5, 0, 0);
  const Points source = Corner(256, 4, 1.0f);
  TranslationVoteOptions options;
  options.max_peaks = 4;
  const std::vector<TranslationPeak> peaks = VoteTranslations(source, target, options);
  ASSERT_GE(peaks.size(), 2u);
  const Eigen::Vector3f a = peaks[0].translation, b = peaks[1].translation;
  const Eigen::Vector3f near = a.x() < b.x() ? a : b, far = a.x() < b.x() ? b : a;
  EXPECT_LT(near.norm(), 0.03) << near.transpose();
  EXPECT_LT((far - Eigen::Vector3f(5, 0, 0)).norm(), 0.03) << far.transpose();
  const std::vector<TranslationPeak> again = VoteTranslations(source, target, options);
  ASSERT_EQ(again.size(), peaks.size());
  for (size_t i = 0; i < peaks.size(); ++i) {
    EXPECT_EQ(again[i].translation, peaks[i].translation);
    EXPECT_EQ(again[i].votes, peaks[i].votes);
  }
}

TEST(VoteTranslations, CoarsensTheCellRatherThanGrowTheGrid) {
  // One outlier 40 away stretches the vote space: at the default cell it would
  // need over 10^6 cells. With a small budget the vote still finds the shift.
  const Points target = Corner(1024, 5);
  const Eigen::Vector3f shift(0.4f, 0.1f, -0.2f);
  Points source = Corner(200, 6, 1.0f).colwise() - shift;
  source.col(0) << 40, 0, 0;
  TranslationVoteOptions options;
  options.max_cells = 1 << 16;
  const std::vector<TranslationPeak> peaks = VoteTranslations(source, target, options);
  ASSERT_FALSE(peaks.empty());
  EXPECT_LT((peaks[0].translation - shift).norm(), 0.1) << peaks[0].translation.transpose();
}

TEST(VoteTranslations, SurvivesAnAstronomicallyFarPoint) {
  // Finite but absurd (a unit mix-up, a corrupt file): the grid stays bounded,
  // and the answer is a translation, not a crash.
  const Points target = Corner(256, 8);
  Points source = Corner(64, 9);
  source.col(3) << 1e30f, -1e30f, 1e30f;
  TranslationVoteOptions options;
  options.max_cells = 1 << 12;
  const std::vector<TranslationPeak> peaks = VoteTranslations(source, target, options);
  ASSERT_FALSE(peaks.empty());
  EXPECT_TRUE(peaks[0].translation.allFinite());
  // Differences beyond float's range are refused rather than looped over.
  source.col(3) << 3e38f, 0, 0;
  Points far_target = target;
  far_target.col(0) << -3e38f, 0, 0;
  EXPECT_THROW(VoteTranslations(source, far_target, options), Error);
}

TEST(VoteTranslations, RefusesBadInputWithItsReason) {
  const Points good = Corner(64, 7);
  const auto message = [&](const Points& s, const Points& t,
                           const TranslationVoteOptions& o) -> std::string {
    try {
      VoteTranslations(s, t, o);
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      return e.what();
    }
    return "no error";
  };
  EXPECT_NE(message(Points(3, 0), good, {}).find("empty"), std::string::npos);
  Points bad = good;
  bad(1, 5) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(message(good, bad, {}).find("non-finite"), std::string::npos);
  TranslationVoteOptions o;
  o.cell = 0;
  EXPECT_NE(message(good, good, o).find("cell must be > 0"), std::string::npos);
  o.cell = std::numeric_limits<double>::infinity();
  EXPECT_NE(message(good, good, o).find("cell must be > 0"), std::string::npos);
  o = {};
  o.max_peaks = 0;
  EXPECT_NE(message(good, good, o).find("max_peaks must be >= 1, got 0"), std::string::npos);
  o = {};
  o.min_separation = 2;
  EXPECT_NE(message(good, good, o).find("min_separation must be >= 3, got 2"), std::string::npos);
  o = {};
  o.max_source = 0;
  EXPECT_NE(message(good, good, o).find("max_source"), std::string::npos);
  o = {};
  o.max_cells = 26;
  EXPECT_NE(message(good, good, o).find("max_cells must be >= 27, got 26"), std::string::npos);
}

}  // namespace
}  // namespace r3pm
