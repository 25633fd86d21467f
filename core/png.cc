// PNG in and out through libpng: the one translation unit of binpick that includes it.
#include "core/png.h"

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>
#include <stdexcept>
#include <string>

#include <zlib.h>

#include "core/error.h"

namespace binpick::core {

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

std::vector<uint8_t> EncodeGray16Png(int width, int height, std::span<const uint16_t> samples,
                                     int level) {
  BINPICK_THROW_UNLESS(
      width > 0 && height > 0 && samples.size() == static_cast<size_t>(width) * height,
      "16-bit grey image of " << width << "x" << height << " needs "
                              << static_cast<size_t>(width) * height << " samples, got "
                              << samples.size());
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    rows[r] = reinterpret_cast<png_bytep>(
        const_cast<uint16_t*>(&samples[static_cast<std::size_t>(r) * width]));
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
  return WritePngRows(l, rows, samples.size());
}

Result<Gray16Image> DecodeGray16Png(std::span<const uint8_t> png) {
  using R = Result<Gray16Image>;
  if (png.size() < 8 || png_sig_cmp(png.data(), 0, 8) != 0)
    return R::Error("PNG does not decode: not a PNG");
  // libpng reports errors by longjmp (its default), which must not cross C++ frames: everything
  // that lives across the setjmp is made before it
  png_structp reader = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, PngWarning);
  if (reader == nullptr) throw std::runtime_error("libpng could not start");
  png_infop info = png_create_info_struct(reader);
  PngSource source{png, 0};
  Gray16Image image;
  std::vector<png_bytep> rows;
  bool wrong_kind = false;
  if (setjmp(png_jmpbuf(reader)) != 0) {
    png_destroy_read_struct(&reader, &info, nullptr);
    return R::Error("PNG does not decode");
  }
  png_set_read_fn(reader, &source, ReadBytes);
  png_read_info(reader, info);
  if (png_get_bit_depth(reader, info) != 16 ||
      png_get_color_type(reader, info) != PNG_COLOR_TYPE_GRAY) {
    wrong_kind = true;
  } else {
    image.width = static_cast<int>(png_get_image_width(reader, info));
    image.height = static_cast<int>(png_get_image_height(reader, info));
    image.samples.resize(static_cast<std::size_t>(image.width) * image.height);
    rows.resize(static_cast<std::size_t>(image.height));
    for (int r = 0; r < image.height; ++r) {
      rows[r] =
          reinterpret_cast<png_bytep>(&image.samples[static_cast<std::size_t>(r) * image.width]);
    }
    png_set_swap(reader);  // PNG's big-endian samples to this machine's little-endian
    png_read_image(reader, rows.data());
    png_read_end(reader, nullptr);
  }
  png_destroy_read_struct(&reader, &info, nullptr);
  if (wrong_kind) return R::Error("PNG is not 16-bit single-channel");
  return R::Ok(std::move(image));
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

}  // namespace binpick::core
