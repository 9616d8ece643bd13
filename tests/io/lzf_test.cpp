#include "r3pm/io/lzf.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "io_test_support.h"

namespace r3pm {
namespace {

using ::testing::HasSubstr;

std::vector<std::uint8_t> Decompress(const std::vector<std::uint8_t>& stream, std::size_t size) {
  std::vector<std::uint8_t> out(size);
  LzfDecompress(stream, out);
  return out;
}

std::vector<std::uint8_t> Bytes(const std::string& text) {
  return {text.begin(), text.end()};
}

TEST(Lzf, DecodesLiteralRunThenBackReference) {
  // "abc" literally, then 3 bytes from 3 back.
  const std::vector<std::uint8_t> stream = {2, 'a', 'b', 'c', (1 << 5) | 0, 2};
  EXPECT_EQ(Decompress(stream, 6), Bytes("abcabc"));
}

TEST(Lzf, DecodesOverlappingBackReferenceAsRun) {
  // 'x', then 5 bytes from 1 back: a run.
  const std::vector<std::uint8_t> stream = {0, 'x', (3 << 5) | 0, 0};
  EXPECT_EQ(Decompress(stream, 6), Bytes("xxxxxx"));
}

TEST(Lzf, DecodesLongBackReferenceWithLengthByte) {
  // Length field 7 plus extension 10: 7 + 10 + 2 = 19 bytes from 2 back.
  const std::vector<std::uint8_t> stream = {1, 'a', 'b', (7 << 5) | 0, 10, 1};
  const std::string expected = "ab" + std::string("abababababababababa");
  EXPECT_EQ(Decompress(stream, expected.size()), Bytes(expected));
}

TEST(Lzf, RoundTripsTestEncoder) {
  std::string input;
  for (int i = 0; i < 3000; ++i) input.push_back(static_cast<char>((i * i) % 7 + (i % 300 == 0)));
  const std::string compressed = testing::LzfCompressForTest(input);
  ASSERT_LT(compressed.size(), input.size() / 2);
  EXPECT_EQ(Decompress(Bytes(compressed), input.size()), Bytes(input));
}

TEST(Lzf, RejectsBackReferenceBeforeStart) {
  const std::vector<std::uint8_t> stream = {0, 'a', (1 << 5) | 0, 5};
  const Error error = testing::CaughtError([&] { Decompress(stream, 4); });
  EXPECT_EQ(error.code(), ErrorCode::kDataLoss);
  EXPECT_THAT(error.what(), HasSubstr("before the start"));
}

TEST(Lzf, RejectsTruncatedLiteralRun) {
  const std::vector<std::uint8_t> stream = {5, 'a', 'b'};
  const Error error = testing::CaughtError([&] { Decompress(stream, 6); });
  EXPECT_EQ(error.code(), ErrorCode::kDataLoss);
  EXPECT_THAT(error.what(), HasSubstr("passes the end of the input"));
}

TEST(Lzf, RejectsOutputOfWrongSize) {
  const std::vector<std::uint8_t> stream = {2, 'a', 'b', 'c'};
  const Error shorter = testing::CaughtError([&] { Decompress(stream, 5); });
  EXPECT_EQ(shorter.code(), ErrorCode::kDataLoss);
  EXPECT_THAT(shorter.what(), HasSubstr("decompresses to 3 bytes, expected 5"));
  const Error longer = testing::CaughtError([&] { Decompress(stream, 2); });
  EXPECT_THAT(longer.what(), HasSubstr("exceeds the expected 2 bytes"));
}

}  // namespace
}  // namespace r3pm
