// The one translation unit of storage that includes libpng and zlib: depth and colour PNGs, and
// the cloud and index codecs.
#include "storage/codecs.h"

#include <limits>

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>

#include <zlib.h>

namespace binpick::storage {

using core::Result;

namespace {

void AppendBytes(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
void NoFlush(png_structp) {}
[[noreturn]] void PngError(png_structp, png_const_charp message) {
  throw std::runtime_error(std::string("libpng could not encode a PNG: ") + message);
}
void PngWarning(png_structp, png_const_charp) {}

// How one PNG is written: its header, row filters and zlib settings.
struct PngLayout {
  int width = 0, height = 0;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_RGB_ALPHA;
  int filters = PNG_FILTER_SUB;
  int level = 1;
  int strategy = Z_DEFAULT_STRATEGY;
  bool swap_16 = false;  // samples are little-endian 16-bit (PNG stores them big-endian)
};

// `rows[r]` points at row r's bytes.
std::vector<uint8_t> WritePngRows(const PngLayout& l, const std::vector<png_bytep>& rows,
                                  std::size_t reserve) {
  std::vector<uint8_t> out;
  out.reserve(reserve);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, PngError, PngWarning);
  if (png == nullptr) throw std::runtime_error("libpng could not start");
  png_infop info = png_create_info_struct(png);
  struct Guard {
    png_structp* png;
    png_infop* info;
    ~Guard() { png_destroy_write_struct(png, info); }
  } guard{&png, &info};
  png_set_write_fn(png, &out, AppendBytes, NoFlush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(l.width), static_cast<png_uint_32>(l.height),
               l.bit_depth, l.color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, l.filters);
  png_set_compression_level(png, std::clamp(l.level, 0, 9));
  png_set_compression_strategy(png, l.strategy);
  png_write_info(png, info);
  if (l.swap_16) png_set_swap(png);
  png_write_image(png, const_cast<png_bytepp>(rows.data()));
  png_write_end(png, nullptr);
  return out;
}

}  // namespace

std::vector<uint8_t> EncodeDepthPng(const core::DepthImage& image, int level) {
  image.Validate();
  // libpng directly, not cv::imencode: OpenCV 4.6 always lets libpng try all five row filters
  // (adaptive), which doubles the encoding time of a depth image; one Sub filter and Huffman
  // coding give a file of the same size (docs/performance.md has the figures)
  const int width = image.camera.width;
  const int height = image.camera.height;
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    rows[r] = reinterpret_cast<png_bytep>(
        const_cast<uint16_t*>(&image.depth[static_cast<std::size_t>(r) * width]));
  }
  PngLayout l;
  l.width = width;
  l.height = height;
  l.bit_depth = 16;
  l.color_type = PNG_COLOR_TYPE_GRAY;
  l.filters = PNG_FILTER_SUB;
  l.level = level;
  l.strategy = Z_HUFFMAN_ONLY;
  l.swap_16 = true;
  return WritePngRows(l, rows, image.depth.size());
}

namespace {

// libpng reads from this span; past its end is an error (a truncated file)
struct PngSource {
  std::span<const uint8_t> bytes;
  std::size_t pos = 0;
};
void ReadBytes(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > src->bytes.size() - src->pos) png_error(png, "the PNG is truncated");
  std::memcpy(out, src->bytes.data() + src->pos, n);
  src->pos += n;
}

}  // namespace

Result<std::vector<uint16_t>> DecodeDepthPng(std::span<const uint8_t> png,
                                             const core::PinholeCamera& camera) {
  using R = Result<std::vector<uint16_t>>;
  if (png.size() < 8 || png_sig_cmp(png.data(), 0, 8) != 0)
    return R::Error("depth PNG does not decode: not a PNG");
  // libpng reports errors by longjmp (its default), which must not cross C++ frames: everything
  // that lives across the setjmp is made before it
  png_structp reader =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, PngWarning);
  if (reader == nullptr) throw std::runtime_error("libpng could not start");
  png_infop info = png_create_info_struct(reader);
  PngSource source{png, 0};
  std::vector<uint16_t> depth;
  std::vector<png_bytep> rows;
  std::string problem;
  if (setjmp(png_jmpbuf(reader)) != 0) {
    png_destroy_read_struct(&reader, &info, nullptr);
    return R::Error("depth PNG does not decode");
  }
  png_set_read_fn(reader, &source, ReadBytes);
  png_read_info(reader, info);
  const int width = static_cast<int>(png_get_image_width(reader, info));
  const int height = static_cast<int>(png_get_image_height(reader, info));
  if (png_get_bit_depth(reader, info) != 16 || png_get_color_type(reader, info) != PNG_COLOR_TYPE_GRAY) {
    problem = "depth PNG is not 16-bit single-channel";
  } else if (width != camera.width || height != camera.height) {
    problem = "depth PNG is " + std::to_string(width) + "x" + std::to_string(height) +
              ", the camera " + std::to_string(camera.width) + "x" +
              std::to_string(camera.height);
  } else {
    depth.resize(static_cast<std::size_t>(width) * height);
    rows.resize(static_cast<std::size_t>(height));
    for (int r = 0; r < height; ++r)
      rows[r] = reinterpret_cast<png_bytep>(&depth[static_cast<std::size_t>(r) * width]);
    png_set_swap(reader);  // PNG's big-endian samples to this machine's little-endian
    png_read_image(reader, rows.data());
    png_read_end(reader, nullptr);
  }
  png_destroy_read_struct(&reader, &info, nullptr);
  if (!problem.empty()) return R::Error(problem);
  return R::Ok(std::move(depth));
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

std::vector<uint8_t> EncodeRgbPng(int width, int height, std::span<const uint8_t> rgb) {
  BINPICK_THROW_UNLESS(
      width > 0 && height > 0 && rgb.size() == static_cast<size_t>(width) * height * 3,
      "RGB image of " << width << "x" << height << " needs "
                      << static_cast<size_t>(width) * height * 3 << " bytes, got " << rgb.size());
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    rows[r] = const_cast<png_bytep>(&rgb[static_cast<std::size_t>(r) * width * 3]);
  }
  PngLayout l;
  l.width = width;
  l.height = height;
  l.color_type = PNG_COLOR_TYPE_RGB;
  l.filters = PNG_ALL_FILTERS;
  l.level = 6;
  return WritePngRows(l, rows, rgb.size() / 2);
}

std::vector<uint8_t> EncodeRgbaPng(int width, int height, std::span<const uint8_t> rgba,
                                   int level) {
  BINPICK_THROW_UNLESS(
      width > 0 && height > 0 && rgba.size() == static_cast<size_t>(width) * height * 4,
      "RGBA image of " << width << "x" << height << " needs "
                       << static_cast<size_t>(width) * height * 4 << " bytes, got " << rgba.size());
  std::vector<png_bytep> rows(static_cast<size_t>(height));
  for (int y = 0; y < height; ++y)
    rows[static_cast<size_t>(y)] =
        const_cast<png_bytep>(rgba.data()) + static_cast<size_t>(y) * width * 4;
  PngLayout l;
  l.width = width;
  l.height = height;
  l.filters = PNG_FILTER_UP | PNG_FILTER_SUB;
  l.level = level;
  return WritePngRows(l, rows, rgba.size() / 4);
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
