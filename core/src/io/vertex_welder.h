#pragma once
// STL stores every triangle's three corners separately. Welding bit-identical
// corners gives the same indexed mesh the other formats produce (and a cloud
// without each vertex repeated about six times).

#include <cstdint>
#include <cstring>
#include <unordered_map>
#include <vector>

namespace r3pm::io {

class VertexWelder {
 public:
  explicit VertexWelder(std::size_t expected_corners) {
    index_.reserve(expected_corners / 4);
    xyz_.reserve(3 * (expected_corners / 4));
  }

  int Add(float x, float y, float z) {
    // +0.0f folds -0.0 into 0.0 so that both weld.
    const float v[3] = {x + 0.0f, y + 0.0f, z + 0.0f};
    Key key;
    std::memcpy(key.bits, v, sizeof(v));
    const auto [it, inserted] = index_.try_emplace(key, static_cast<int>(xyz_.size() / 3));
    if (inserted) xyz_.insert(xyz_.end(), v, v + 3);
    return it->second;
  }

  const std::vector<float>& xyz() const { return xyz_; }

 private:
  struct Key {
    std::uint32_t bits[3];
    bool operator==(const Key& other) const {
      return bits[0] == other.bits[0] && bits[1] == other.bits[1] && bits[2] == other.bits[2];
    }
  };
  struct KeyHash {
    std::size_t operator()(const Key& key) const {
      std::uint64_t h = key.bits[0] * 0x9E3779B97F4A7C15ull;
      h ^= (key.bits[1] + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
      h ^= (key.bits[2] + 0x165667B19E3779F9ull) * 0x94D049BB133111EBull;
      return static_cast<std::size_t>(h ^ (h >> 31));
    }
  };

  std::unordered_map<Key, int, KeyHash> index_;
  std::vector<float> xyz_;
};

}  // namespace r3pm::io
