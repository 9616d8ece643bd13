#pragma once
// Helpers shared by the io tests: tiny writers for fixture files (every
// fixture is generated at test time), a naive LZF encoder, and a way to catch
// the r3pm::Error a call should throw.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "r3pm/common/error.h"
#include "r3pm/common/types.h"

namespace r3pm::testing {

inline void WriteFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// Appends the bytes of `value` in the requested byte order.
template <class T>
void AppendScalar(std::string& out, T value, bool big_endian = false) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// The error `call` throws; a test failure (and kInternal) if it throws none.
inline Error CaughtError(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& error) {
    return error;
  }
  ADD_FAILURE() << "expected an r3pm::Error";
  return Error(ErrorCode::kInternal, "<no error thrown>");
}

// A unit cube as 8 corners and 6 quads (outward, counter-clockwise), so that
// readers must fan-triangulate into 12 triangles.
struct QuadCube {
  std::vector<std::array<float, 3>> corners;
  std::vector<std::array<int, 4>> quads;
};

inline QuadCube MakeQuadCube() {
  QuadCube cube;
  for (int i = 0; i < 8; ++i)
    cube.corners.push_back({float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1) + 0.5f});
  cube.quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  return cube;
}

// Corner i of a triangle as read back, to compare with the source corners.
inline std::array<float, 3> Corner(const Points& vertices, int index) {
  return {vertices(0, index), vertices(1, index), vertices(2, index)};
}

// A greedy LZF encoder (liblzf stream format) good enough for small fixtures:
// literal runs of up to 32 bytes, back-references of 3..264 bytes up to 8192 back.
inline std::string LzfCompressForTest(const std::string& input) {
  std::string out;
  std::string literals;
  auto flush = [&] {
    for (std::size_t i = 0; i < literals.size(); i += 32) {
      const std::size_t n = std::min<std::size_t>(32, literals.size() - i);
      out.push_back(static_cast<char>(n - 1));
      out.append(literals, i, n);
    }
    literals.clear();
  };
  std::size_t pos = 0;
  while (pos < input.size()) {
    std::size_t best_length = 0;
    std::size_t best_distance = 0;
    for (std::size_t distance = 1; distance <= std::min<std::size_t>(pos, 8192); ++distance) {
      std::size_t length = 0;
      while (length < 264 && pos + length < input.size() &&
             input[pos + length] == input[pos - distance + length])
        ++length;
      if (length > best_length) {
        best_length = length;
        best_distance = distance;
      }
    }
    if (best_length < 3) {
      literals.push_back(input[pos++]);
      continue;
    }
    flush();
    const std::size_t l = best_length - 2;
    const std::size_t offset = best_distance - 1;
    if (l < 7) {
      out.push_back(static_cast<char>((l << 5) | (offset >> 8)));
    } else {
      out.push_back(static_cast<char>((7 << 5) | (offset >> 8)));
      out.push_back(static_cast<char>(l - 7));
    }
    out.push_back(static_cast<char>(offset & 0xff));
    pos += best_length;
  }
  flush();
  return out;
}

}  // namespace r3pm::testing
