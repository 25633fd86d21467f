#pragma once
/// @file
/// An 8-bit RGBA image as the renderer reads it back, its PNG files, and a tolerant comparison
/// for golden-image tests.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/result.h"

namespace binpick::render {

/// An 8-bit RGBA image, rows top to bottom, 4 bytes a pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  ///< width · height · 4 bytes

  /// A width × height image filled with one colour.
  static Image Filled(int width, int height, uint8_t r, uint8_t g, uint8_t b, uint8_t a = 255);
  /// The pixel at column x, row y (0, 0 top left). Aborts outside the image.
  const uint8_t* at(int x, int y) const;
  uint8_t* at(int x, int y);
};

/// Writes `image` as an RGBA PNG (atomically: a reader never sees half a file).
core::Result<core::Unit> WritePng(const std::filesystem::path& path, const Image& image);
/// The PNG's bytes in memory.
std::vector<uint8_t> EncodePng(const Image& image);
/// Reads a PNG of any channel count as RGBA.
core::Result<Image> ReadPng(const std::filesystem::path& path);

/// How two images of one size differ, per channel value (0…255).
struct ImageDifference {
  double mean_abs = 0;       ///< mean absolute difference over all channels
  int max_abs = 0;           ///< largest absolute difference
  double fraction_over = 0;  ///< of pixels with a channel differing by more than threshold
};
/// @throws std::invalid_argument if the sizes differ (the message gives both).
ImageDifference CompareImages(const Image& a, const Image& b, int threshold = 32);

}  // namespace binpick::render
