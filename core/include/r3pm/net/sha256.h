#pragma once
// SHA-256 (FIPS 180-4) for the weights file's checksum. Our own small
// implementation keeps the core free of a crypto dependency; it guards against
// corruption, not against an attacker who can rewrite the file.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace r3pm {

using Sha256Digest = std::array<uint8_t, 32>;

class Sha256 {
 public:
  Sha256();
  void Update(const void* data, size_t size);
  Sha256Digest Finish();  // the object must not be updated afterwards

 private:
  void Compress(const uint8_t* block);

  std::array<uint32_t, 8> state_;
  std::array<uint8_t, 64> buffer_{};
  size_t buffered_ = 0;
  uint64_t total_bytes_ = 0;
};

Sha256Digest ComputeSha256(const void* data, size_t size);
std::string ToHex(const Sha256Digest& digest);  // 64 lower-case hex digits

}  // namespace r3pm
