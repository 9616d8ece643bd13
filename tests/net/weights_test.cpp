#include "r3pm/net/weights.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <limits>

#include "net_test_support.h"
#include "r3pm/common/error.h"
#include "r3pm/net/sha256.h"
#include "support/temp_dir.h"

namespace r3pm {
namespace {

using testing::SmallArchitecture;
using testing::TempDir;
using testing::TinyArchitecture;

std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

uint32_t HeaderLength(const std::string& bytes) {
  uint32_t n;
  std::memcpy(&n, bytes.data() + 12, 4);
  return n;
}

// Rewrites the JSON header with `edit` and re-seals the file with a valid
// checksum, so the loader's structural checks (not the checksum) must catch it.
std::string WithEditedHeader(const std::string& bytes,
                             const std::function<void(std::string&)>& edit) {
  const uint32_t length = HeaderLength(bytes);
  std::string header = bytes.substr(16, length);
  edit(header);
  std::string out = bytes.substr(0, 12);
  const auto new_length = static_cast<uint32_t>(header.size());
  out.append(reinterpret_cast<const char*>(&new_length), 4);
  out += header;
  out += bytes.substr(16 + length, bytes.size() - 16 - length - 32);
  const Sha256Digest digest = ComputeSha256(out.data(), out.size());
  out.append(reinterpret_cast<const char*>(digest.data()), 32);
  return out;
}

void Replace(std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from << " not in header " << text;
  text.replace(at, from.size(), to);
}

// Loads `bytes` from a file and returns the error, failing if it loads.
Error LoadError(const TempDir& dir, const std::string& bytes) {
  const auto path = dir / "edited.r3w";
  WriteBytes(path, bytes);
  try {
    LoadWeights(path);
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "file loaded although it should be rejected";
  return Error(ErrorCode::kInternal, "");
}

class WeightsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    weights_ = RandomWeights(TinyArchitecture(), 11);
    weights_.model_version = "test-1";
    weights_.metadata_json = R"({"trainer":"unit test","epochs":3})";
    SaveWeights(path_, weights_);
    bytes_ = ReadBytes(path_);
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "tiny.r3w";
  Weights weights_;
  std::string bytes_;
};

TEST_F(WeightsFile, RoundTripIsBitEqual) {
  const Weights loaded = LoadWeights(path_);
  EXPECT_EQ(loaded.architecture.Difference(weights_.architecture), "");
  EXPECT_EQ(loaded.model_version, "test-1");
  EXPECT_EQ(loaded.metadata_json, R"({"trainer":"unit test","epochs":3})");
  EXPECT_EQ(loaded.checksum, weights_.checksum);
  EXPECT_EQ(loaded.checksum.rfind("sha256:", 0), 0u);
  ASSERT_EQ(loaded.tensors.size(), weights_.tensors.size());
  for (const auto& [name, tensor] : weights_.tensors) {
    const Tensor& other = loaded.tensors.at(name);
    EXPECT_EQ(other.shape, tensor.shape) << name;
    ASSERT_EQ(other.values.size(), tensor.values.size()) << name;
    EXPECT_EQ(std::memcmp(other.values.data(), tensor.values.data(), tensor.values.size() * 4), 0)
        << name;
  }
}

TEST_F(WeightsFile, LayoutIsMagicVersionHeaderAlignedDataChecksum) {
  EXPECT_EQ(bytes_.substr(0, 8), std::string("R3PMW\0\0\1", 8));
  uint32_t version;
  std::memcpy(&version, bytes_.data() + 8, 4);
  EXPECT_EQ(version, 1u);
  EXPECT_EQ((16 + HeaderLength(bytes_)) % 64, 0u);
  const Sha256Digest digest = ComputeSha256(bytes_.data(), bytes_.size() - 32);
  EXPECT_EQ(std::memcmp(digest.data(), bytes_.data() + bytes_.size() - 32, 32), 0);
  const std::string header = bytes_.substr(16, HeaderLength(bytes_));
  EXPECT_NE(header.find(R"("feature_dim":8)"), std::string::npos) << header;
  EXPECT_NE(header.find(R"({"name":"phi.0.weight","shape":[4,3],"dtype":"float32","offset":0})"),
            std::string::npos)
      << header;
}

TEST_F(WeightsFile, EveryFlippedByteIsRejected) {
  for (size_t i = 0; i < bytes_.size(); ++i) {
    std::string corrupt = bytes_;
    corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5A);
    try {
      ParseWeights(corrupt, "flipped");
      ADD_FAILURE() << "flipped byte " << i << " of " << bytes_.size() << " was accepted";
    } catch (const Error& e) {
      if (i >= 16) {  // past magic, version and header length: the checksum catches it
        EXPECT_EQ(e.code(), ErrorCode::kDataLoss) << i << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos)
            << i << ": " << e.what();
      }
    }
  }
}

TEST_F(WeightsFile, TruncatedFileIsRejectedWithBothSizes) {
  const auto cut = dir_ / "cut.r3w";
  for (size_t keep :
       {size_t{0}, size_t{20}, size_t{47}, size_t{200}, bytes_.size() - 100, bytes_.size() - 1}) {
    WriteBytes(cut, bytes_.substr(0, keep));
    try {
      LoadWeights(cut);
      ADD_FAILURE() << "truncated to " << keep << " bytes was accepted";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.code(), ErrorCode::kDataLoss) << what;
      EXPECT_NE(what.find("truncated"), std::string::npos) << what;
      EXPECT_TRUE(what.ends_with("found " + std::to_string(keep))) << what;
      if (keep >= 16 + HeaderLength(bytes_) + 32) {
        EXPECT_NE(what.find("expected " + std::to_string(bytes_.size()) + " bytes"),
                  std::string::npos)
            << what;
      }
    }
  }
}

TEST_F(WeightsFile, HeaderTensorShapeMismatchNamesTheTensorAndBothShapes) {
  const Error e = LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                              Replace(h, R"("name":"phi.1.weight","shape":[8,4])",
                                      R"("name":"phi.1.weight","shape":[8,5])");
                            }));
  const std::string what = e.what();
  EXPECT_NE(what.find("'phi.1.weight'"), std::string::npos) << what;
  EXPECT_NE(what.find("[8,5]"), std::string::npos) << what;
  EXPECT_NE(what.find("[8,4]"), std::string::npos) << what;
}

TEST_F(WeightsFile, ArchitectureFieldThatContradictsTheFileNamesTheField) {
  const Error dim = LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                                Replace(h, R"("feature_dim":8)", R"("feature_dim":9)");
                              }));
  EXPECT_NE(std::string(dim.what()).find("feature_dim"), std::string::npos) << dim.what();

  const Error groups = LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                                   Replace(h, R"("param_groups":[2,2])", R"("param_groups":[3,2])");
                                 }));
  EXPECT_EQ(groups.code(), ErrorCode::kUnsupported);
  EXPECT_NE(std::string(groups.what()).find("param_groups"), std::string::npos) << groups.what();

  // Wider phi in the architecture than in the tensor list: the first tensor that differs is named.
  const Error widths = LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                                   Replace(h, R"("phi_widths":[3,4,8])", R"("phi_widths":[3,5,8])");
                                 }));
  EXPECT_NE(std::string(widths.what()).find("'phi.0.weight'"), std::string::npos) << widths.what();

  const Error typed =
      LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                  Replace(h, R"("sinkhorn_iterations":5)", R"("sinkhorn_iterations":"five")");
                }));
  EXPECT_NE(std::string(typed.what()).find("sinkhorn_iterations"), std::string::npos)
      << typed.what();
}

TEST_F(WeightsFile, MissingAndExtraTensorsInTheHeaderAreNamed) {
  const Error missing = LoadError(dir_, WithEditedHeader(bytes_, [](std::string& h) {
                                    const auto at = h.find(R"(,{"name":"param.head.1.bias")");
                                    ASSERT_NE(at, std::string::npos);
                                    h.erase(at, h.find('}', at) - at + 1);
                                  }));
  EXPECT_NE(std::string(missing.what()).find("'param.head.1.bias'"), std::string::npos)
      << missing.what();
}

TEST_F(WeightsFile, NonFiniteTensorValueIsRejectedNamingTheTensor) {
  std::string corrupt = bytes_.substr(0, bytes_.size() - 32);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(corrupt.data() + corrupt.size() - 4, &nan, 4);  // last value of the last tensor
  const Sha256Digest digest = ComputeSha256(corrupt.data(), corrupt.size());
  corrupt.append(reinterpret_cast<const char*>(digest.data()), 32);
  const Error e = LoadError(dir_, corrupt);
  EXPECT_EQ(e.code(), ErrorCode::kDataLoss);
  EXPECT_NE(std::string(e.what()).find("'param.head.1.bias'"), std::string::npos) << e.what();
}

TEST_F(WeightsFile, OtherFormatVersionIsUnsupported) {
  std::string other = bytes_;
  other[8] = 2;
  const Error e = LoadError(dir_, other);
  EXPECT_EQ(e.code(), ErrorCode::kUnsupported);
  EXPECT_NE(std::string(e.what()).find("format version 2"), std::string::npos) << e.what();
}

TEST(LoadWeights, ContextVariantRoundTripsItsLocalContext) {
  TempDir dir;
  Weights w = RandomWeights(testing::SmallContextArchitecture(), 4);
  SaveWeights(dir / "context.r3w", w);
  const Weights loaded = LoadWeights(dir / "context.r3w");
  EXPECT_EQ(loaded.architecture.Difference(w.architecture), "");
  EXPECT_EQ(loaded.architecture.local_radius, 0.3);
  EXPECT_EQ(loaded.tensors.at("local.1.weight").values, w.tensors.at("local.1.weight").values);
}

TEST_F(WeightsFile, FileWithoutLocalContextFieldsLoadsAsThePapersVariant) {
  // Files written before local context existed lack its three fields.
  const std::string old = WithEditedHeader(bytes_, [](std::string& header) {
    Replace(header, R"("local_neighbors":16,)", "");
    Replace(header, R"("local_radius":0.2,)", "");
    Replace(header, R"("local_widths":[],)", "");
  });
  const auto path = dir_ / "old.r3w";
  WriteBytes(path, old);
  const Weights loaded = LoadWeights(path);
  EXPECT_FALSE(loaded.architecture.has_local_context());
  EXPECT_EQ(loaded.architecture.Difference(weights_.architecture), "");
}

TEST(LoadWeights, MissingFileIsNotFound) {
  TempDir dir;
  try {
    LoadWeights(dir / "absent.r3w");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_NE(std::string(e.what()).find("absent.r3w"), std::string::npos);
  }
}

TEST(SaveWeights, RejectsNonFiniteValuesAndBadMetadata) {
  TempDir dir;
  Weights w = RandomWeights(TinyArchitecture(), 1);
  w.metadata_json = "not json";
  EXPECT_THROW(SaveWeights(dir / "a.r3w", w), Error);
  w.metadata_json = "{}";
  w.tensors.at("phi.0.bias").values[1] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(SaveWeights(dir / "a.r3w", w), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.r3w"));
}

TEST(ValidateWeights, NamesMissingExtraAndMisshapenTensors) {
  const Weights good = RandomWeights(SmallArchitecture(), 2);
  EXPECT_NO_THROW(ValidateWeights(good));

  Weights missing = good;
  missing.tensors.erase("param.norm.1.weight");
  try {
    ValidateWeights(missing);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'param.norm.1.weight'"), std::string::npos) << e.what();
  }

  Weights shaped = good;
  shaped.tensors.at("phi.1.weight").shape = {32, 15};
  try {
    ValidateWeights(shaped);
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'phi.1.weight'"), std::string::npos) << what;
    EXPECT_NE(what.find("[32,15]"), std::string::npos) << what;
    EXPECT_NE(what.find("[32,16]"), std::string::npos) << what;
  }

  Weights extra = good;
  extra.tensors["phi.9.weight"] = Tensor{{1}, {0.0f}};
  try {
    ValidateWeights(extra);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'phi.9.weight'"), std::string::npos) << e.what();
  }
}

TEST(RandomWeights, DeterministicPerSeedWithIdentityGroupNorm) {
  const Weights a = RandomWeights(SmallArchitecture(), 5),
                b = RandomWeights(SmallArchitecture(), 5);
  const Weights c = RandomWeights(SmallArchitecture(), 6);
  EXPECT_EQ(a.tensors.at("phi.1.weight").values, b.tensors.at("phi.1.weight").values);
  EXPECT_NE(a.tensors.at("phi.1.weight").values, c.tensors.at("phi.1.weight").values);
  for (float v : a.tensors.at("param.norm.0.weight").values) EXPECT_EQ(v, 1.0f);
  for (float v : a.tensors.at("param.head_norm.0.bias").values) EXPECT_EQ(v, 0.0f);
  const float bound = std::sqrt(6.0f / 16.0f);
  for (float v : a.tensors.at("phi.1.weight").values) EXPECT_LE(std::abs(v), bound);
}

}  // namespace
}  // namespace r3pm
