#include "render/image.h"

#include <cstdlib>
#include <stdexcept>
#include <string>

#include <stb_image.h>

#include "core/error.h"
#include "core/file_io.h"
#include "core/png.h"

namespace binpick::render {

Image Image::Filled(int width, int height, uint8_t r, uint8_t g, uint8_t b, uint8_t a) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("image size " + std::to_string(width) + "x" +
                                std::to_string(height) + " must be positive");
  Image im;
  im.width = width;
  im.height = height;
  im.rgba.resize(static_cast<size_t>(width) * height * 4);
  for (size_t i = 0; i < im.rgba.size(); i += 4) {
    im.rgba[i] = r;
    im.rgba[i + 1] = g;
    im.rgba[i + 2] = b;
    im.rgba[i + 3] = a;
  }
  return im;
}

const uint8_t* Image::at(int x, int y) const {
  BINPICK_DEMAND(x >= 0 && y >= 0 && x < width && y < height);
  return rgba.data() + (static_cast<size_t>(y) * width + x) * 4;
}

uint8_t* Image::at(int x, int y) {
  BINPICK_DEMAND(x >= 0 && y >= 0 && x < width && y < height);
  return rgba.data() + (static_cast<size_t>(y) * width + x) * 4;
}

std::vector<uint8_t> EncodePng(const Image& image) {
  BINPICK_DEMAND(image.width > 0 && image.height > 0 &&
                 image.rgba.size() == static_cast<size_t>(image.width) * image.height * 4);
  return core::EncodeRgbaPng(image.width, image.height, image.rgba);
}

core::Result<core::Unit> WritePng(const std::filesystem::path& path, const Image& image) {
  return core::WriteFileAtomic(path, EncodePng(image));
}

core::Result<Image> ReadPng(const std::filesystem::path& path) {
  using R = core::Result<Image>;
  int w = 0, h = 0, channels = 0;
  uint8_t* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
  if (data == nullptr)
    return R::Error("cannot read " + path.string() + " as an image: " + stbi_failure_reason());
  Image im;
  im.width = w;
  im.height = h;
  im.rgba.assign(data, data + static_cast<size_t>(w) * h * 4);
  stbi_image_free(data);
  return R::Ok(std::move(im));
}

ImageDifference CompareImages(const Image& a, const Image& b, int threshold) {
  if (a.width != b.width || a.height != b.height)
    throw std::invalid_argument("images differ in size: " + std::to_string(a.width) + "x" +
                                std::to_string(a.height) + " and " + std::to_string(b.width) + "x" +
                                std::to_string(b.height));
  ImageDifference d;
  if (a.rgba.empty()) return d;
  double sum = 0;
  size_t over = 0;
  for (size_t i = 0; i < a.rgba.size(); i += 4) {
    int pixel_max = 0;
    for (size_t c = 0; c < 4; ++c) {
      const int diff = std::abs(int{a.rgba[i + c]} - int{b.rgba[i + c]});
      sum += diff;
      pixel_max = std::max(pixel_max, diff);
    }
    d.max_abs = std::max(d.max_abs, pixel_max);
    over += pixel_max > threshold;
  }
  d.mean_abs = sum / static_cast<double>(a.rgba.size());
  d.fraction_over = static_cast<double>(over) / static_cast<double>(a.rgba.size() / 4);
  return d;
}

}  // namespace binpick::render
