#include "r3pm/net/architecture.h"

#include <gtest/gtest.h>

#include "net_test_support.h"
#include "r3pm/common/error.h"

namespace r3pm {
namespace {

TEST(Architecture, PaperTensorsInFileOrder) {
  const auto specs = PaperArchitecture().Tensors();
  ASSERT_EQ(specs.size(), 10u + 20u + 10u);  // phi 5 x 2, conv+norm 5 x 4, head 3 x 2 + 2 x 2
  EXPECT_EQ(specs[0].name, "phi.0.weight");
  EXPECT_EQ(specs[0].shape, (std::vector<int64_t>{64, 3}));
  EXPECT_EQ(specs[9].name, "phi.4.bias");
  EXPECT_EQ(specs[9].shape, (std::vector<int64_t>{1024}));
  EXPECT_EQ(specs[10].name, "param.conv.0.weight");
  EXPECT_EQ(specs[10].shape, (std::vector<int64_t>{64, 4}));
  EXPECT_EQ(specs[12].name, "param.norm.0.weight");
  EXPECT_EQ(specs[30].name, "param.head.0.weight");
  EXPECT_EQ(specs[30].shape, (std::vector<int64_t>{512, 1024}));
  EXPECT_EQ(specs[32].name, "param.head_norm.0.weight");
  EXPECT_EQ(specs[38].name, "param.head.2.weight");
  EXPECT_EQ(specs[38].shape, (std::vector<int64_t>{2, 256}));
  EXPECT_EQ(specs[39].name, "param.head.2.bias");
  EXPECT_EQ(PaperArchitecture().feature_dim(), 1024);
}

TEST(Architecture, DifferenceNamesTheFirstDifferingField) {
  Architecture a = PaperArchitecture(), b = PaperArchitecture();
  EXPECT_EQ(a.Difference(b), "");
  b.global_feature = GlobalFeatureMode::kAdd;
  EXPECT_EQ(a.Difference(b), "global_feature: none vs add");
  b = a;
  b.param_head_groups = {16, 8};
  EXPECT_EQ(a.Difference(b), "param_head_groups: [16,16] vs [16,8]");
}

TEST(Architecture, ValidationNamesTheUnsupportedField) {
  auto expect_field = [](Architecture a, const std::string& field) {
    try {
      ValidateArchitecture(a);
      ADD_FAILURE() << "accepted an architecture with a bad " << field;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kUnsupported);
      EXPECT_NE(std::string(e.what()).find("'" + field + "'"), std::string::npos) << e.what();
    }
  };
  EXPECT_NO_THROW(ValidateArchitecture(PaperArchitecture()));
  Architecture a = PaperArchitecture();
  a.phi_widths[0] = 6;
  expect_field(a, "phi_widths");
  a = PaperArchitecture();
  a.param_groups = {8, 8, 8, 8, 7};
  expect_field(a, "param_groups");
  a = PaperArchitecture();
  a.param_head = {1024, 512, 256, 3};
  expect_field(a, "param_head");
  a = PaperArchitecture();
  a.param_head = {512, 256, 2};
  expect_field(a, "param_head");
  a = PaperArchitecture();
  a.sinkhorn_iterations = 0;
  expect_field(a, "sinkhorn_iterations");
  EXPECT_NO_THROW(ValidateArchitecture(ContextArchitecture()));
  a = ContextArchitecture();
  a.local_widths[0] = 4;
  expect_field(a, "local_widths");
  a = ContextArchitecture();
  a.local_neighbors = 0;
  expect_field(a, "local_neighbors");
  a = ContextArchitecture();
  a.local_radius = -0.1;
  expect_field(a, "local_radius");
}

TEST(Architecture, ContextVariantAppendsLocalContextToPhi) {
  const Architecture a = ContextArchitecture();
  EXPECT_EQ(a.variant, "context");
  EXPECT_TRUE(a.has_local_context());
  EXPECT_FALSE(PaperArchitecture().has_local_context());
  EXPECT_EQ(a.feature_dim(), a.phi_widths.back() + a.local_widths.back());
  const auto specs = a.Tensors();
  // The local branch's layers come last, after ParamNet.
  EXPECT_EQ(specs[specs.size() - 6].name, "local.0.weight");
  EXPECT_EQ(specs[specs.size() - 6].shape, (std::vector<int64_t>{64, kLocalPairInputs}));
  EXPECT_EQ(specs.back().name, "local.2.bias");
  EXPECT_EQ(a.Difference(PaperArchitecture()), "variant: context vs paper");
  Architecture b = a;
  b.local_radius = 0.3;
  EXPECT_EQ(a.Difference(b).rfind("local_radius", 0), 0u) << a.Difference(b);
  EXPECT_EQ(ArchitectureForVariant("context").Difference(a), "");
  EXPECT_EQ(ArchitectureForVariant("paper").Difference(PaperArchitecture()), "");
  EXPECT_THROW(ArchitectureForVariant("ppf"), Error);
}

TEST(Architecture, GlobalFeatureModeRoundTripsThroughText) {
  EXPECT_EQ(GlobalFeatureModeFromString(ToString(GlobalFeatureMode::kAdd)),
            GlobalFeatureMode::kAdd);
  EXPECT_EQ(GlobalFeatureModeFromString("none"), GlobalFeatureMode::kNone);
  EXPECT_THROW(GlobalFeatureModeFromString("concat"), Error);
}

}  // namespace
}  // namespace r3pm
