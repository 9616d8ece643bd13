#pragma once
// Loads a scalar of either byte order from unaligned memory.

#include <algorithm>
#include <bit>
#include <cstring>

namespace r3pm::io {

inline constexpr bool kHostIsLittleEndian = std::endian::native == std::endian::little;

template <class T>
T LoadScalar(const unsigned char* bytes, bool swap) {
  unsigned char copy[sizeof(T)];
  std::memcpy(copy, bytes, sizeof(T));
  if (swap) std::reverse(copy, copy + sizeof(T));
  T value;
  std::memcpy(&value, copy, sizeof(T));
  return value;
}

template <class T>
T LoadLittleEndian(const unsigned char* bytes) {
  return LoadScalar<T>(bytes, !kHostIsLittleEndian);
}

}  // namespace r3pm::io
