// The store's codecs: depth images as PNG (through core/png.h), clouds and index lists (zlib).
#include "storage/codecs.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/png.h"

namespace binpick::storage {

using core::Result;

std::vector<uint8_t> EncodeDepthPng(const core::DepthImage& image, int level) {
  image.Validate();
  // one Sub filter and Huffman coding: OpenCV 4.6's encoder lets libpng try all five row
  // filters (adaptive), which doubles the encoding time of a depth image for a file of the same
  // size (docs/performance.md has the figures)
  return core::EncodeGray16Png(image.camera.width, image.camera.height, image.depth, level);
}

Result<std::vector<uint16_t>> DecodeDepthPng(std::span<const uint8_t> png,
                                             const core::PinholeCamera& camera) {
  using R = Result<std::vector<uint16_t>>;
  auto image = core::DecodeGray16Png(png);
  if (!image) return R::Error("depth " + image.error());
  const core::Gray16Image& d = image.value();
  if (d.width != camera.width || d.height != camera.height) {
    return R::Error("depth PNG is " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                    ", the camera " + std::to_string(camera.width) + "x" +
                    std::to_string(camera.height));
  }
  return R::Ok(std::move(image).value().samples);
}

namespace {
constexpr uint32_t kCloudMagic = 0x31435042;  // "BPC1"
}

std::vector<uint8_t> EncodeCloud(std::span<const Eigen::Vector3f> points) {
  const std::size_t n = points.size();
  const std::size_t raw_size = n * 12;
  // byte plane b holds byte b of every point's 12 bytes
  std::vector<uint8_t> shuffled(raw_size);
  const auto* raw = reinterpret_cast<const uint8_t*>(points.data());
  static_assert(sizeof(Eigen::Vector3f) == 12);
  for (std::size_t i = 0; i < n; ++i) {
    for (int b = 0; b < 12; ++b) shuffled[b * n + i] = raw[i * 12 + b];
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw_size));
  std::vector<uint8_t> out(8 + packed_size);
  const uint32_t count = static_cast<uint32_t>(n);
  std::memcpy(out.data(), &kCloudMagic, 4);
  std::memcpy(out.data() + 4, &count, 4);
  if (compress2(out.data() + 8, &packed_size, shuffled.data(), static_cast<uLong>(raw_size), 6) !=
      Z_OK) {
    throw std::runtime_error("zlib could not compress a cloud");
  }
  out.resize(8 + packed_size);
  return out;
}

Result<std::vector<Eigen::Vector3f>> DecodeCloud(std::span<const uint8_t> bytes) {
  using R = Result<std::vector<Eigen::Vector3f>>;
  uint32_t magic = 0;
  uint32_t count = 0;
  if (bytes.size() < 8) return R::Error("cloud data is truncated");
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&count, bytes.data() + 4, 4);
  if (magic != kCloudMagic) return R::Error("cloud data has a bad magic number");
  const std::size_t raw_size = static_cast<std::size_t>(count) * 12;
  std::vector<uint8_t> shuffled(raw_size);
  uLongf out_size = static_cast<uLongf>(raw_size);
  if (uncompress(shuffled.data(), &out_size, bytes.data() + 8,
                 static_cast<uLong>(bytes.size() - 8)) != Z_OK ||
      out_size != raw_size) {
    return R::Error("cloud data is corrupted");
  }
  std::vector<Eigen::Vector3f> points(count);
  auto* raw = reinterpret_cast<uint8_t*>(points.data());
  for (std::size_t i = 0; i < count; ++i) {
    for (int b = 0; b < 12; ++b)
      raw[i * 12 + b] = shuffled[static_cast<std::size_t>(b) * count + i];
  }
  return R::Ok(std::move(points));
}

std::vector<uint8_t> EncodeIndices(std::span<const int> indices) {
  std::vector<uint8_t> out;
  out.reserve(indices.size() + 4);
  int64_t previous = -1;
  for (std::size_t k = 0; k < indices.size(); ++k) {
    BINPICK_THROW_UNLESS(indices[k] > previous, "EncodeIndices: index " << indices[k] << " at " << k
                                                                        << " is not increasing");
    auto delta = static_cast<uint64_t>(indices[k] - previous);
    previous = indices[k];
    do {
      uint8_t byte = delta & 0x7f;
      delta >>= 7;
      if (delta != 0) byte |= 0x80;
      out.push_back(byte);
    } while (delta != 0);
  }
  return out;
}

core::Result<std::vector<int>> DecodeIndices(std::span<const uint8_t> bytes) {
  using R = core::Result<std::vector<int>>;
  std::vector<int> out;
  int64_t value = -1;
  uint64_t delta = 0;
  int shift = 0;
  for (const uint8_t byte : bytes) {
    if (shift > 28) return R::Error("segment indices: a varint is too long");
    delta |= static_cast<uint64_t>(byte & 0x7f) << shift;
    shift += 7;
    if ((byte & 0x80) == 0) {
      value += static_cast<int64_t>(delta);
      if (value > std::numeric_limits<int>::max()) return R::Error("segment indices overflow");
      out.push_back(static_cast<int>(value));
      delta = 0;
      shift = 0;
    }
  }
  if (shift != 0) return R::Error("segment indices: the last varint is truncated");
  return R::Ok(std::move(out));
}

}  // namespace binpick::storage
