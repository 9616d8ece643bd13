#include "r3pm/net/weights.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "r3pm/common/error.h"
#include "r3pm/net/sha256.h"

namespace r3pm {
namespace {

using Json = nlohmann::ordered_json;

// Layout (models/README.md): magic, u32 version, u32 header length, JSON header
// padded with spaces so the tensors start 64-byte aligned, float32 tensors,
// SHA-256 of everything before it.
constexpr std::array<char, 8> kMagic = {'R', '3', 'P', 'M', 'W', '\0', '\0', '\1'};
constexpr uint32_t kFormatVersion = 1;
constexpr size_t kPreambleBytes = 16;
constexpr size_t kChecksumBytes = 32;
constexpr size_t kDataAlignment = 64;
static_assert(std::endian::native == std::endian::little, "the .r3w reader assumes little-endian");

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::ostringstream out;
  out << '[';
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? "," : "") << shape[i];
  out << ']';
  return out.str();
}

[[noreturn]] void Fail(ErrorCode code, const std::string& source, const std::string& what) {
  throw Error(code, "weights file " + source + ": " + what);
}

uint32_t ReadU32(const std::string& bytes, size_t offset) {
  uint32_t value;
  std::memcpy(&value, bytes.data() + offset, sizeof value);
  return value;
}

void AppendU32(std::string& bytes, uint32_t value) {
  bytes.append(reinterpret_cast<const char*>(&value), sizeof value);
}

Json ArchitectureToJson(const Architecture& a) {
  return Json{{"variant", a.variant},
              {"phi_widths", a.phi_widths},
              {"global_feature", ToString(a.global_feature)},
              {"param_widths", a.param_widths},
              {"param_groups", a.param_groups},
              {"param_head", a.param_head},
              {"param_head_groups", a.param_head_groups},
              {"sinkhorn_iterations", a.sinkhorn_iterations},
              {"local_widths", a.local_widths},
              {"local_neighbors", a.local_neighbors},
              {"local_radius", a.local_radius},
              {"feature_dim", a.feature_dim()}};
}

// Reads header field `key` as T, naming the field when it is missing or mistyped.
template <typename T>
T Field(const Json& object, const std::string& key, const std::string& where,
        const std::string& path) {
  if (!object.is_object() || !object.contains(key))
    Fail(ErrorCode::kDataLoss, path, "header lacks field '" + where + key + "'");
  try {
    return object.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    Fail(ErrorCode::kDataLoss, path,
         "header field '" + where + key + "' has the wrong type: " + object.at(key).dump());
  }
}

Architecture ArchitectureFromJson(const Json& j, const std::string& path) {
  const std::string where = "architecture.";
  Architecture a;
  a.variant = Field<std::string>(j, "variant", where, path);
  a.phi_widths = Field<std::vector<int>>(j, "phi_widths", where, path);
  const auto mode = Field<std::string>(j, "global_feature", where, path);
  try {
    a.global_feature = GlobalFeatureModeFromString(mode);
  } catch (const Error& e) {
    Fail(ErrorCode::kUnsupported, path,
         std::string("header field 'architecture.global_feature': ") + e.what());
  }
  a.param_widths = Field<std::vector<int>>(j, "param_widths", where, path);
  a.param_groups = Field<std::vector<int>>(j, "param_groups", where, path);
  a.param_head = Field<std::vector<int>>(j, "param_head", where, path);
  a.param_head_groups = Field<std::vector<int>>(j, "param_head_groups", where, path);
  a.sinkhorn_iterations = Field<int>(j, "sinkhorn_iterations", where, path);
  // Files written before local context existed have none of its fields.
  if (j.contains("local_widths")) {
    a.local_widths = Field<std::vector<int>>(j, "local_widths", where, path);
    a.local_neighbors = Field<int>(j, "local_neighbors", where, path);
    a.local_radius = Field<double>(j, "local_radius", where, path);
  }
  try {
    ValidateArchitecture(a);
  } catch (const Error& e) {
    Fail(e.code(), path, e.what());
  }
  const int feature_dim = Field<int>(j, "feature_dim", where, path);
  if (feature_dim != a.feature_dim())
    Fail(ErrorCode::kDataLoss, path,
         "header field 'architecture.feature_dim' is " + std::to_string(feature_dim) +
             " but phi and local context give " + std::to_string(a.feature_dim()));
  return a;
}

std::string ReadFile(const std::filesystem::path& file) {
  const std::string path = file.string();
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) Fail(ErrorCode::kNotFound, path, "does not exist");
  if (!std::filesystem::is_regular_file(file, ec))
    Fail(ErrorCode::kInvalidArgument, path, "is not a regular file");
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) Fail(ErrorCode::kNotFound, path, "cannot be read: " + ec.message());
  std::ifstream in(file, std::ios::binary);
  if (!in) Fail(ErrorCode::kNotFound, path, "cannot be opened");
  std::string bytes(size, '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(size)))
    Fail(ErrorCode::kDataLoss, path, "could not read " + std::to_string(size) + " bytes");
  return bytes;
}

// Expected file size from the header's tensor list, or 0 when it cannot be read.
size_t DeclaredSize(const std::string& bytes, uint32_t header_length) {
  try {
    const Json header = Json::parse(bytes.substr(kPreambleBytes, header_length));
    size_t data = 0;
    for (const auto& t : header.at("tensors")) {
      int64_t numel = 1;
      for (const auto& d : t.at("shape")) numel *= d.get<int64_t>();
      data += static_cast<size_t>(numel) * sizeof(float);
    }
    return kPreambleBytes + header_length + data + kChecksumBytes;
  } catch (const std::exception&) {
    return 0;
  }
}

}  // namespace

void ValidateWeights(const Weights& weights) {
  ValidateArchitecture(weights.architecture);
  const auto specs = weights.architecture.Tensors();
  for (const TensorSpec& spec : specs) {
    const auto it = weights.tensors.find(spec.name);
    if (it == weights.tensors.end())
      throw Error(ErrorCode::kInvalidArgument, "network weights lack tensor '" + spec.name +
                                                   "' (shape " + ShapeText(spec.shape) + ")");
    if (it->second.shape != spec.shape)
      throw Error(ErrorCode::kInvalidArgument,
                  "network tensor '" + spec.name + "' has shape " + ShapeText(it->second.shape) +
                      ", the architecture expects " + ShapeText(spec.shape));
    if (static_cast<int64_t>(it->second.values.size()) != spec.numel())
      throw Error(ErrorCode::kInvalidArgument, "network tensor '" + spec.name + "' holds " +
                                                   std::to_string(it->second.values.size()) +
                                                   " values, its shape " + ShapeText(spec.shape) +
                                                   " needs " + std::to_string(spec.numel()));
  }
  if (weights.tensors.size() != specs.size())
    for (const auto& [name, tensor] : weights.tensors) {
      bool known = false;
      for (const TensorSpec& spec : specs) known = known || spec.name == name;
      if (!known)
        throw Error(ErrorCode::kInvalidArgument, "network weights hold tensor '" + name +
                                                     "' (shape " + ShapeText(tensor.shape) +
                                                     ") that the architecture does not have");
    }
}

void SaveWeights(const std::filesystem::path& path, Weights& weights) {
  ValidateWeights(weights);
  Json metadata;
  try {
    metadata = Json::parse(weights.metadata_json.empty() ? "{}" : weights.metadata_json);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidArgument,
                "weights metadata for " + path.string() + " is not valid JSON: " + e.what());
  }
  if (!metadata.is_object())
    throw Error(ErrorCode::kInvalidArgument,
                "weights metadata for " + path.string() + " must be a JSON object");

  Json tensors = Json::array();
  size_t offset = 0;
  const auto specs = weights.architecture.Tensors();
  for (const TensorSpec& spec : specs) {
    const Tensor& t = weights.tensors.at(spec.name);
    for (size_t i = 0; i < t.values.size(); ++i)
      if (!std::isfinite(t.values[i]))
        throw Error(ErrorCode::kInvalidArgument, "cannot save " + path.string() + ": tensor '" +
                                                     spec.name + "' value " + std::to_string(i) +
                                                     " is not finite");
    tensors.push_back(
        Json{{"name", spec.name}, {"shape", spec.shape}, {"dtype", "float32"}, {"offset", offset}});
    offset += t.values.size() * sizeof(float);
  }
  const Json header = {{"format", "r3pm-weights"},
                       {"architecture", ArchitectureToJson(weights.architecture)},
                       {"model_version", weights.model_version},
                       {"metadata", metadata},
                       {"tensors", tensors},
                       {"data_bytes", offset}};
  std::string header_text = header.dump();
  const size_t unaligned = (kPreambleBytes + header_text.size()) % kDataAlignment;
  if (unaligned != 0) header_text.append(kDataAlignment - unaligned, ' ');

  std::string bytes(kMagic.begin(), kMagic.end());
  AppendU32(bytes, kFormatVersion);
  AppendU32(bytes, static_cast<uint32_t>(header_text.size()));
  bytes += header_text;
  bytes.reserve(bytes.size() + offset + kChecksumBytes);
  for (const TensorSpec& spec : specs) {
    const auto& values = weights.tensors.at(spec.name).values;
    bytes.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
  }
  const Sha256Digest digest = ComputeSha256(bytes.data(), bytes.size());
  bytes.append(reinterpret_cast<const char*>(digest.data()), digest.size());

  // Write beside the target and rename, so a reader never sees half a file.
  std::filesystem::path partial = path;
  partial += ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    if (!out || !out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())))
      throw Error(ErrorCode::kInvalidArgument, "cannot write weights file " + partial.string());
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec)
    throw Error(ErrorCode::kInvalidArgument,
                "cannot move " + partial.string() + " to " + path.string() + ": " + ec.message());
  weights.checksum = "sha256:" + ToHex(digest);
}

Weights LoadWeights(const std::filesystem::path& path) {
  return ParseWeights(ReadFile(path), path.string());
}

Weights ParseWeights(const std::string& bytes, const std::string& path) {
  const size_t size = bytes.size();
  const auto truncated = [&](size_t expected, const char* qualifier) {
    Fail(ErrorCode::kDataLoss, path,
         "truncated: expected " + std::string(qualifier) + std::to_string(expected) +
             " bytes, found " + std::to_string(size));
  };
  if (size < kPreambleBytes + kChecksumBytes)
    truncated(kPreambleBytes + kChecksumBytes, "at least ");
  if (std::memcmp(bytes.data(), kMagic.data(), kMagic.size()) != 0)
    Fail(ErrorCode::kDataLoss, path, "not an R3PM weights file (bad magic bytes)");
  const uint32_t version = ReadU32(bytes, 8);
  if (version != kFormatVersion)
    Fail(ErrorCode::kUnsupported, path,
         "format version " + std::to_string(version) + " is not supported (this build reads " +
             std::to_string(kFormatVersion) + ")");
  const uint32_t header_length = ReadU32(bytes, 12);
  if (size < kPreambleBytes + size_t{header_length} + kChecksumBytes)
    truncated(kPreambleBytes + size_t{header_length} + kChecksumBytes, "at least ");

  const size_t body = size - kChecksumBytes;
  const Sha256Digest digest = ComputeSha256(bytes.data(), body);
  if (std::memcmp(digest.data(), bytes.data() + body, kChecksumBytes) != 0) {
    // A short file fails the checksum too; say which it is when the header tells.
    if (const size_t declared = DeclaredSize(bytes, header_length); declared > size)
      truncated(declared, "");
    Sha256Digest stored;
    std::memcpy(stored.data(), bytes.data() + body, kChecksumBytes);
    Fail(ErrorCode::kDataLoss, path,
         "checksum mismatch (stored sha256:" + ToHex(stored) +
             ", computed sha256:" + ToHex(digest) + ")");
  }

  Json header;
  try {
    header = Json::parse(bytes.substr(kPreambleBytes, header_length));
  } catch (const nlohmann::json::exception& e) {
    Fail(ErrorCode::kDataLoss, path, std::string("header is not valid JSON: ") + e.what());
  }
  Weights weights;
  weights.architecture = ArchitectureFromJson(Field<Json>(header, "architecture", "", path), path);
  weights.model_version = Field<std::string>(header, "model_version", "", path);
  const Json metadata = Field<Json>(header, "metadata", "", path);
  if (!metadata.is_object())
    Fail(ErrorCode::kDataLoss, path, "header field 'metadata' is not an object");
  weights.metadata_json = metadata.dump();

  // The header's tensor list must be exactly the architecture's, in order,
  // contiguous; every size is checked before anything is allocated.
  const Json listed = Field<Json>(header, "tensors", "", path);
  const auto specs = weights.architecture.Tensors();
  if (!listed.is_array()) Fail(ErrorCode::kDataLoss, path, "header field 'tensors' is not a list");
  const size_t data_begin = kPreambleBytes + header_length;
  const size_t data_size = body - data_begin;
  size_t offset = 0;
  for (size_t i = 0; i < std::max(specs.size(), listed.size()); ++i) {
    if (i >= listed.size())
      Fail(ErrorCode::kDataLoss, path,
           "tensor '" + specs[i].name + "' (shape " + ShapeText(specs[i].shape) +
               ") is missing from the header");
    const Json& entry = listed[i];
    const std::string where = "tensors[" + std::to_string(i) + "].";
    const auto name = Field<std::string>(entry, "name", where, path);
    const auto shape = Field<std::vector<int64_t>>(entry, "shape", where, path);
    if (i >= specs.size())
      Fail(ErrorCode::kDataLoss, path,
           "header lists tensor '" + name + "' (shape " + ShapeText(shape) +
               ") that the architecture does not have");
    if (name != specs[i].name)
      Fail(ErrorCode::kDataLoss, path,
           "header lists tensor '" + name + "' where the architecture expects '" + specs[i].name +
               "'");
    if (shape != specs[i].shape)
      Fail(ErrorCode::kDataLoss, path,
           "tensor '" + name + "' has shape " + ShapeText(shape) +
               " in the header, the architecture expects " + ShapeText(specs[i].shape));
    if (const auto dtype = Field<std::string>(entry, "dtype", where, path); dtype != "float32")
      Fail(ErrorCode::kUnsupported, path,
           "tensor '" + name + "' has dtype '" + dtype + "', only float32 is read");
    if (const auto at = Field<size_t>(entry, "offset", where, path); at != offset)
      Fail(ErrorCode::kDataLoss, path,
           "tensor '" + name + "' starts at byte " + std::to_string(at) + ", expected " +
               std::to_string(offset));
    offset += static_cast<size_t>(specs[i].numel()) * sizeof(float);
  }
  if (offset != data_size) {
    if (offset > data_size) truncated(data_begin + offset + kChecksumBytes, "");
    Fail(ErrorCode::kDataLoss, path,
         "holds " + std::to_string(data_size - offset) + " bytes after its last tensor");
  }

  offset = data_begin;
  for (const TensorSpec& spec : specs) {
    Tensor t;
    t.shape = spec.shape;
    t.values.resize(static_cast<size_t>(spec.numel()));
    std::memcpy(t.values.data(), bytes.data() + offset, t.values.size() * sizeof(float));
    offset += t.values.size() * sizeof(float);
    for (size_t v = 0; v < t.values.size(); ++v)
      if (!std::isfinite(t.values[v]))
        Fail(ErrorCode::kDataLoss, path,
             "tensor '" + spec.name + "' value " + std::to_string(v) + " is not finite");
    weights.tensors.emplace(spec.name, std::move(t));
  }
  weights.checksum = "sha256:" + ToHex(digest);
  return weights;
}

}  // namespace r3pm
