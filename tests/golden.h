#pragma once
// The tests' one comparison with a golden image: tests/data/golden/<name>.png, which
// BINPICK_UPDATE_GOLDEN=1 rewrites from `image`. A picture that differs is written beside the
// temporary folder's <name>_actual.png for a person to look at.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "render/image.h"

namespace binpick::testing {

inline void ExpectGolden(const render::Image& image, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path golden = fs::path(BINPICK_TEST_DATA_DIR) / "golden" / (name + ".png");
  if (std::getenv("BINPICK_UPDATE_GOLDEN") != nullptr) {
    ASSERT_TRUE(render::WritePng(golden, image));
    return;
  }
  const auto expected = render::ReadPng(golden);
  ASSERT_TRUE(expected) << expected.error() << " (BINPICK_UPDATE_GOLDEN=1 writes it)";
  const render::ImageDifference d = render::CompareImages(image, expected.value());
  EXPECT_LT(d.mean_abs, 0.5) << name;
  EXPECT_LT(d.fraction_over, 0.002)
      << name << ": " << d.fraction_over * 100 << " % of pixels differ";
  if (d.fraction_over >= 0.002)
    (void)render::WritePng(fs::temp_directory_path() / (name + "_actual.png"), image);
}

}  // namespace binpick::testing
