#pragma once
// LZF decompression (Marc Lehmann's liblzf format), as used by PCL's
// "DATA binary_compressed" PCD files. Public so that it can be tested on
// hand-made streams.

#include <cstdint>
#include <span>

namespace r3pm {

// Decompresses `compressed` into exactly output.size() bytes. Throws
// r3pm::Error(kDataLoss) if the stream is corrupt (a back-reference before the
// start, a run past either end) or does not produce exactly output.size() bytes.
void LzfDecompress(std::span<const std::uint8_t> compressed, std::span<std::uint8_t> output);

}  // namespace r3pm
