#include "r3pm/io/lzf.h"

#include <cstring>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm {
namespace {

[[noreturn]] void Corrupt(const std::string& what, std::size_t at) {
  throw Error(ErrorCode::kDataLoss,
              "corrupt LZF stream at input byte " + std::to_string(at) + ": " + what);
}

}  // namespace

// Each control byte c is either a literal run (c < 32: copy the next c + 1
// bytes) or a back-reference: length (c >> 5) + 2, extended by one more byte
// when that field is 7, at distance ((c & 31) << 8 | next byte) + 1 behind the
// output position. Copies may overlap their own output (run-length encoding).
void LzfDecompress(std::span<const std::uint8_t> compressed, std::span<std::uint8_t> output) {
  const std::size_t in_size = compressed.size();
  const std::size_t out_size = output.size();
  std::size_t in = 0;
  std::size_t out = 0;
  while (in < in_size) {
    const std::size_t control = compressed[in++];
    if (control < 32) {
      const std::size_t length = control + 1;
      if (in + length > in_size)
        Corrupt("literal run of " + std::to_string(length) + " bytes passes the end of the input",
                in - 1);
      if (out + length > out_size)
        Corrupt("output exceeds the expected " + std::to_string(out_size) + " bytes", in - 1);
      std::memcpy(output.data() + out, compressed.data() + in, length);
      in += length;
      out += length;
      continue;
    }
    std::size_t length = control >> 5;
    if (length == 7) {
      if (in >= in_size) Corrupt("back-reference length passes the end of the input", in - 1);
      length += compressed[in++];
    }
    length += 2;
    if (in >= in_size) Corrupt("back-reference offset passes the end of the input", in - 1);
    const std::size_t distance = (((control & 31) << 8) | compressed[in++]) + 1;
    if (distance > out) Corrupt("back-reference before the start of the output", in - 2);
    if (out + length > out_size)
      Corrupt("output exceeds the expected " + std::to_string(out_size) + " bytes", in - 2);
    const std::size_t from = out - distance;
    if (distance >= length) {
      std::memcpy(output.data() + out, output.data() + from, length);
    } else {  // overlapping: each byte may be one this copy just wrote
      for (std::size_t k = 0; k < length; ++k) output[out + k] = output[from + k];
    }
    out += length;
  }
  if (out != out_size)
    throw Error(ErrorCode::kDataLoss, "LZF stream decompresses to " + std::to_string(out) +
                                          " bytes, expected " + std::to_string(out_size));
}

}  // namespace r3pm
