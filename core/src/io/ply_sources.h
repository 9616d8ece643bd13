#pragma once
// The two ways a PLY body is stored, behind one small interface so that the
// element walker (ply_reader.cpp) is written once: read a value as float, read
// an integer (list counts, indices), or skip a value. Both throw r3pm::Error
// without the file name; the walker adds it with the element and record.

#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "byte_order.h"
#include "ply_header.h"
#include "r3pm/common/error.h"
#include "text_cursor.h"

namespace r3pm::io {

class PlyBinarySource {
 public:
  PlyBinarySource(std::string_view body, bool big_endian)
      : begin_(reinterpret_cast<const unsigned char*>(body.data())),
        p_(begin_),
        end_(begin_ + body.size()),
        swap_(big_endian == kHostIsLittleEndian) {}

  float ReadFloat(PlyType type) { return static_cast<float>(ReadDouble(type)); }

  std::int64_t ReadInteger(PlyType type) {
    if (type != PlyType::kFloat32 && type != PlyType::kFloat64) return ReadIntegral(type);
    const double value = ReadDouble(type);
    if (!(std::floor(value) == value && std::abs(value) < 9.0e15))
      throw Error(ErrorCode::kInvalidArgument, "expected an integer, got " + std::to_string(value));
    return static_cast<std::int64_t>(value);
  }

  void Skip(PlyType type) { Take(PlyTypeSize(type)); }

  bool swap() const { return swap_; }
  static constexpr bool is_ascii() { return false; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

  // The next `size` bytes, for elements of fixed-size records read in bulk.
  const unsigned char* Take(std::size_t size) {
    if (static_cast<std::size_t>(end_ - p_) < size)
      throw Error(ErrorCode::kDataLoss, "data ends after " + std::to_string(p_ - begin_) +
                                            " body bytes (truncated file)");
    const unsigned char* at = p_;
    p_ += size;
    return at;
  }

 private:
  template <class T>
  T Load() {
    return LoadScalar<T>(Take(sizeof(T)), swap_);
  }
  std::int64_t ReadIntegral(PlyType type) {
    switch (type) {
      case PlyType::kInt8:
        return Load<std::int8_t>();
      case PlyType::kUInt8:
        return Load<std::uint8_t>();
      case PlyType::kInt16:
        return Load<std::int16_t>();
      case PlyType::kUInt16:
        return Load<std::uint16_t>();
      case PlyType::kInt32:
        return Load<std::int32_t>();
      case PlyType::kUInt32:
        return Load<std::uint32_t>();
      default:
        return 0;
    }
  }
  double ReadDouble(PlyType type) {
    if (type == PlyType::kFloat32) return Load<float>();
    if (type == PlyType::kFloat64) return Load<double>();
    return static_cast<double>(ReadIntegral(type));
  }

  const unsigned char* begin_;
  const unsigned char* p_;
  const unsigned char* end_;
  bool swap_;
};

// One value of a fixed-size binary record.
inline float LoadPlyValue(const unsigned char* at, PlyType type, bool swap) {
  switch (type) {
    case PlyType::kInt8:
      return LoadScalar<std::int8_t>(at, swap);
    case PlyType::kUInt8:
      return LoadScalar<std::uint8_t>(at, swap);
    case PlyType::kInt16:
      return LoadScalar<std::int16_t>(at, swap);
    case PlyType::kUInt16:
      return LoadScalar<std::uint16_t>(at, swap);
    case PlyType::kInt32:
      return static_cast<float>(LoadScalar<std::int32_t>(at, swap));
    case PlyType::kUInt32:
      return static_cast<float>(LoadScalar<std::uint32_t>(at, swap));
    case PlyType::kFloat32:
      return LoadScalar<float>(at, swap);
    case PlyType::kFloat64:
      return static_cast<float>(LoadScalar<double>(at, swap));
  }
  return 0.0f;
}

class PlyAsciiSource {
 public:
  PlyAsciiSource(std::string_view body, std::size_t first_line)
      : cursor_(body, first_line), end_(body.data() + body.size()) {}

  float ReadFloat(PlyType type) {
    Next();
    if (type == PlyType::kFloat64) {
      double value;
      if (cursor_.Parse(value)) return static_cast<float>(value);
    } else {
      // Parsing straight to float keeps ascii round trips exact (no double rounding).
      float value;
      if (cursor_.Parse(value)) return value;
    }
    Bad("a number");
  }

  std::int64_t ReadInteger(PlyType) {
    Next();
    std::int64_t value;
    if (!cursor_.Parse(value)) Bad("an integer");
    return value;
  }

  void Skip(PlyType) {
    Next();
    cursor_.Token();
  }

  static constexpr bool is_ascii() { return true; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - cursor_.position()); }

 private:
  void Next() {
    cursor_.SkipWhitespace();
    if (cursor_.AtEnd())
      throw Error(ErrorCode::kDataLoss,
                  "data ends at line " + std::to_string(cursor_.line()) + " (truncated file)");
  }
  [[noreturn]] void Bad(const char* expected) {
    const std::size_t line = cursor_.line();
    throw Error(ErrorCode::kInvalidArgument, "line " + std::to_string(line) + ": expected " +
                                                 expected + ", got '" +
                                                 std::string(Excerpt(cursor_.Token())) + "'");
  }

  TextCursor cursor_;
  const char* end_;
};

}  // namespace r3pm::io
