#pragma once
/// @file
/// PNG images in and out (libpng, private to core): 8-bit RGB and RGBA pictures and 16-bit grey
/// images such as depth. Pixels are row-major, top row first.

#include <cstdint>
#include <span>
#include <vector>

#include "core/result.h"

namespace binpick::core {

/// 16-bit grey samples (row-major, native byte order) as PNG bytes, with the Sub filter and
/// Huffman coding at zlib `level` (0 … 9): fast, and as small as the adaptive filters make it.
/// @throws std::invalid_argument if the size does not match.
std::vector<uint8_t> EncodeGray16Png(int width, int height, std::span<const uint16_t> samples,
                                     int level = 1);

/// A decoded 16-bit grey PNG.
struct Gray16Image {
  int width = 0;
  int height = 0;
  std::vector<uint16_t> samples;  ///< row-major, native byte order
};
/// Decodes a 16-bit single-channel PNG; an error for anything else (other kinds, damaged or
/// truncated bytes).
Result<Gray16Image> DecodeGray16Png(std::span<const uint8_t> png);

/// An 8-bit RGB image (row-major, 3 bytes a pixel) as PNG bytes, for previews.
/// @throws std::invalid_argument if the size does not match.
std::vector<uint8_t> EncodeRgbPng(int width, int height, std::span<const uint8_t> rgb);

/// An 8-bit RGBA image (row-major, top row first, 4 bytes a pixel) as PNG bytes, with the up
/// and sub filters at zlib `level` (rendered pictures: mostly flat colour, where this is fast).
/// @throws std::invalid_argument if the size does not match.
std::vector<uint8_t> EncodeRgbaPng(int width, int height, std::span<const uint8_t> rgba,
                                   int level = 2);

}  // namespace binpick::core
