// Identification against the bundled library: depth-camera frames of bundled
// parts come back as their part, a frame of a part that is not in the library
// comes back unknown, candidates restrict the search, and bad candidate lists
// are refused naming what was wrong. Budgets no machine runs out of and one
// thread: the answers do not depend on the CPU's speed.

#include "r3pm/pipeline/identification.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "r3pm/common/error.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/pipeline/model_loading.h"
#include "r3pm/synth/cad_parts.h"
#include "r3pm/synth/depth_camera.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

class IdentificationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    net_ = LoadModelOrDefault(R3PM_DEFAULT_MODEL, false).net;
    CadLibrarySettings settings;
    settings.threads = 2;
    library_ =
        new CadLibrary(CadLibrary::LoadDirectory(R3PM_DEFAULT_CAD_DIR, net_.get(), settings));
  }
  static void TearDownTestSuite() {
    delete library_;
    library_ = nullptr;
  }

  static TriangleMesh Mesh(const std::string& id) {
    return ReadMesh(std::string(R3PM_DEFAULT_CAD_DIR) + "/" + id + ".ply");
  }
  // One frame of the P4 depth camera (its defaults; the part in mm, at its size).
  static PointCloud Frame(const TriangleMesh& mesh, uint64_t seed) {
    return SimulateDepthFrame(mesh, DepthCameraSettings{}, seed).cloud;
  }
  static IdentificationOptions Options() {
    IdentificationOptions options;
    options.registration.hypotheses.budget_ms = 60000;
    options.budget_ms = 600000;
    return options;
  }
  static IdentificationResult Run(const PointCloud& scan, const IdentificationOptions& options) {
    const Registrar registrar(net_);
    return Identify(registrar, scan, *library_, options);
  }
  static const CandidateResult& Find(const IdentificationResult& r, const std::string& id) {
    const auto it = std::find_if(r.candidates.begin(), r.candidates.end(),
                                 [&](const CandidateResult& c) { return c.cad_id == id; });
    EXPECT_NE(it, r.candidates.end()) << id;
    return *it;
  }
  static double BestScore(const IdentificationResult& r) {
    return r.candidates.front().registration ? r.candidates.front().registration->verdict.score
                                             : 0.0;
  }

  static std::shared_ptr<const R3pmNet> net_;
  static CadLibrary* library_;
};
std::shared_ptr<const R3pmNet> IdentificationTest::net_;
CadLibrary* IdentificationTest::library_ = nullptr;

TEST_F(IdentificationTest, FramesOfBundledPartsAreIdentified) {
  for (const auto& [id, seed] : std::vector<std::pair<std::string, uint64_t>>{
           {"flange", 3}, {"separator", 5}, {"shaft", 1}, {"round_peg", 1}, {"base_plate", 1}}) {
    SCOPED_TRACE(id);
    const IdentificationResult r = Run(Frame(Mesh(id), seed), Options());
    ASSERT_TRUE(r.cad_id.has_value());
    EXPECT_EQ(*r.cad_id, id);
    // With room to spare: the part fits clearly, and clearly better than the rest.
    ASSERT_TRUE(r.candidates.front().registration.has_value());
    EXPECT_EQ(r.candidates.front().cad_id, id);
    EXPECT_GT(BestScore(r), 0.95);
    for (const CandidateResult& c : r.candidates) {
      if (c.cad_id != id && c.registration) {
        EXPECT_LT(c.registration->verdict.score, BestScore(r) - 0.1) << c.cad_id;
      }
    }
    // Every library part is accounted for once, the registered first.
    std::set<std::string> ids;
    bool past_registered = false;
    for (const CandidateResult& c : r.candidates) {
      ids.insert(c.cad_id);
      if (!c.registration) past_registered = true;
      EXPECT_FALSE(past_registered && c.registration.has_value()) << c.cad_id;
    }
    EXPECT_EQ(ids.size(), library_->size());
    EXPECT_GE(r.total_ms, r.prune_ms + r.register_ms - 1e-6);
  }
}

TEST_F(IdentificationTest, PartsSmallerThanTheScanArePrunedBySize) {
  // The base plate is 160 mm long; the pegs' diagonals are 42 mm.
  const IdentificationResult r = Run(Frame(Mesh("base_plate"), 2), Options());
  for (const char* id : {"round_peg", "square_peg"}) {
    const CandidateResult& c = Find(r, id);
    EXPECT_EQ(c.stage, CandidateStage::kPrunedBySize) << id;
    EXPECT_FALSE(c.registration.has_value());
    EXPECT_TRUE(std::isinf(c.shape_distance));
  }
  EXPECT_EQ(Find(r, "base_plate").stage, CandidateStage::kRegistered);
}

TEST_F(IdentificationTest, PartNotInTheLibraryIsUnknown) {
  // A procedural part from seeds no library or training draws from.
  const IdentificationResult r = Run(Frame(GenerateRandomPart(7'000'004), 1), Options());
  EXPECT_FALSE(r.cad_id.has_value());
  // Not a near miss: no registered candidate comes close to the acceptance.
  EXPECT_LT(BestScore(r), Options().accept_score - 0.1);
  EXPECT_GE(std::count_if(r.candidates.begin(), r.candidates.end(),
                          [](const CandidateResult& c) { return c.registration.has_value(); }),
            2);
}

TEST_F(IdentificationTest, CandidatesRestrictTheSearch) {
  IdentificationOptions options = Options();
  options.candidates = {"shaft", "pendulum"};
  const IdentificationResult r = Run(Frame(Mesh("flange"), 3), options);
  EXPECT_FALSE(r.cad_id.has_value());
  ASSERT_EQ(r.candidates.size(), 2u);
  for (const CandidateResult& c : r.candidates)
    EXPECT_TRUE(c.cad_id == "shaft" || c.cad_id == "pendulum") << c.cad_id;

  options.candidates = {"pendulum", "flange"};
  const IdentificationResult found = Run(Frame(Mesh("flange"), 3), options);
  ASSERT_TRUE(found.cad_id.has_value());
  EXPECT_EQ(*found.cad_id, "flange");
}

TEST_F(IdentificationTest, CandidatesInAnotherUnitAreScaledToIt) {
  // The flange in cm beside the shaft in mm: scan_to_cad_scale converts the mm
  // frame into the first candidate's unit, the other gets its own conversion.
  TriangleMesh flange_cm = Mesh("flange");
  flange_cm.vertices *= 0.1f;
  CadLibrarySettings cm;
  cm.unit = LengthUnit::kCentimetre;
  CadLibrary mixed;
  mixed.Add(CadLibrary::BuildModel("flange_cm", flange_cm, net_.get(), cm));
  mixed.Add(CadLibrary::BuildModel("shaft", Mesh("shaft"), net_.get(), {}));
  IdentificationOptions options = Options();
  options.registration.scan_to_cad_scale = 0.1;
  const Registrar registrar(net_);
  const IdentificationResult flange = Identify(registrar, Frame(Mesh("flange"), 3), mixed, options);
  ASSERT_TRUE(flange.cad_id.has_value());
  EXPECT_EQ(*flange.cad_id, "flange_cm");
  const IdentificationResult shaft = Identify(registrar, Frame(Mesh("shaft"), 1), mixed, options);
  ASSERT_TRUE(shaft.cad_id.has_value());
  EXPECT_EQ(*shaft.cad_id, "shaft");
}

TEST_F(IdentificationTest, ParallelCandidatesGiveTheSameAnswer) {
  const PointCloud scan = Frame(Mesh("separator"), 5);
  IdentificationOptions options = Options();
  const IdentificationResult one = Run(scan, options);
  options.registration.threads = 2;
  const IdentificationResult two = Run(scan, options);
  EXPECT_EQ(one.cad_id, two.cad_id);
  ASSERT_EQ(one.candidates.size(), two.candidates.size());
  for (size_t i = 0; i < one.candidates.size(); ++i) {
    EXPECT_EQ(one.candidates[i].cad_id, two.candidates[i].cad_id);
    EXPECT_EQ(one.candidates[i].stage, two.candidates[i].stage);
    ASSERT_EQ(one.candidates[i].registration.has_value(),
              two.candidates[i].registration.has_value());
    if (one.candidates[i].registration) {
      EXPECT_DOUBLE_EQ(one.candidates[i].registration->verdict.score,
                       two.candidates[i].registration->verdict.score);
    }
  }
}

TEST_F(IdentificationTest, ExhaustedBudgetRegistersNothing) {
  IdentificationOptions options = Options();
  options.budget_ms = 0;
  const IdentificationResult r = Run(Frame(Mesh("flange"), 3), options);
  EXPECT_FALSE(r.cad_id.has_value());
  for (const CandidateResult& c : r.candidates) {
    EXPECT_FALSE(c.registration.has_value());
    EXPECT_NE(c.stage, CandidateStage::kRegistered);
  }
  EXPECT_EQ(r.candidates.front().stage, CandidateStage::kNotReached);
}

// The code and message of what Run throws.
template <typename F>
std::pair<ErrorCode, std::string> Thrown(F f) {
  try {
    f();
  } catch (const Error& e) {
    return {e.code(), e.what()};
  }
  ADD_FAILURE() << "no r3pm::Error thrown";
  return {ErrorCode::kInternal, ""};
}

TEST_F(IdentificationTest, BadCandidateListsAreRefused) {
  const PointCloud scan = Frame(Mesh("flange"), 3);
  IdentificationOptions options = Options();

  options.candidates = {"flange", ""};
  auto [code, message] = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(message, HasSubstr("candidate 2 of 2 is an empty CAD id"));

  options.candidates = {"flange", "shaft", "flange"};
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(message, HasSubstr("'flange' is listed twice"));

  options.candidates = {"flange", "no_such_part"};
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kNotFound);
  EXPECT_THAT(message, HasSubstr("'no_such_part'"));

  // Long ids are cut in messages (they reach clients in gRPC metadata).
  const std::string long_id(300, 'x');
  options.candidates = {long_id, long_id};
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(message, Not(HasSubstr(long_id.substr(0, 65))));
  EXPECT_THAT(message, HasSubstr("(300 characters)"));
  options.candidates = {long_id};
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kNotFound);
  EXPECT_THAT(message, Not(HasSubstr(long_id.substr(0, 65))));
}

TEST_F(IdentificationTest, EmptyLibraryAndBadOptionsAreRefused) {
  const PointCloud scan = Frame(Mesh("flange"), 3);
  const Registrar registrar(net_);
  const CadLibrary empty;
  auto [code, message] = Thrown([&] { Identify(registrar, scan, empty, Options()); });
  EXPECT_EQ(code, ErrorCode::kFailedPrecondition);
  EXPECT_THAT(message, HasSubstr("no CAD models loaded"));

  IdentificationOptions options = Options();
  options.shortlist = 0;
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(message, HasSubstr("shortlist"));
  options = Options();
  options.budget_ms = std::nan("");
  std::tie(code, message) = Thrown([&] { Run(scan, options); });
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(message, HasSubstr("budget_ms"));

  PointCloud few;
  few.points = scan.points.leftCols(5);
  std::tie(code, message) = Thrown([&] { Run(few, Options()); });
  EXPECT_EQ(code, ErrorCode::kFailedPrecondition);
  EXPECT_THAT(message, HasSubstr("5 valid points"));
}

}  // namespace
}  // namespace r3pm
