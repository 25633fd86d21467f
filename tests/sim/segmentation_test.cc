// Segmentation on an analytic cloud and on simulated piles scored against the simulator's
// per-pixel ground truth.
#include "core/perception/segmentation.h"

#include <map>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/part_model.h"
#include "core/sim/simulated_cell.h"

namespace binpick::core {
namespace {

// points on a grid over the rectangle [x0, x1] × [y0, y1] at height z, 1 mm apart
void Grid(std::vector<Eigen::Vector3f>& cloud, double x0, double x1, double y0, double y1,
          double z) {
  for (double x = x0; x <= x1 + 1e-9; x += 0.001) {
    for (double y = y0; y <= y1 + 1e-9; y += 0.001) cloud.emplace_back(x, y, z);
  }
}

SegmentationConfig BracketConfig(const sim::BinModel& bin) {
  SegmentationConfig c;
  c.box_inside = {{-bin.inner_x / 2, -bin.inner_y / 2, 0}, {bin.inner_x / 2, bin.inner_y / 2, 1}};
  c.part_extents = Eigen::Vector3d(0.060, 0.040, 0.030);
  return c;
}

TEST(Segmentation, SeparatesPartsRemovesTheBoxAndJudgesSize) {
  const sim::BinModel bin;
  std::vector<Eigen::Vector3f> cloud;
  Grid(cloud, -0.085, 0.085, -0.07, 0.07, 0.0);       // the floor
  Grid(cloud, -0.06, -0.01, -0.03, 0.0, 0.008);       // a plate 50 × 30 mm
  Grid(cloud, 0.02, 0.06, 0.01, 0.04, 0.02);          // another 40 × 30 mm
  Grid(cloud, -0.08, 0.08, 0.045, 0.065, 0.03);       // a long bar 160 × 20 mm: too long
  Grid(cloud, 0.07, 0.072, -0.06, -0.058, 0.01);      // a speck of 9 points: noise
  cloud.emplace_back(0.5, 0.5, 0.5);                  // outside the box
  const std::vector<Segment> s = SegmentCloud(cloud, BracketConfig(bin));
  ASSERT_EQ(s.size(), 3u);
  // largest first: the bar (161 × 21), the 50 × 30 plate, the 40 × 30 plate
  EXPECT_EQ(s[0].indices.size(), 161u * 21u);
  EXPECT_FALSE(s[0].part_sized);
  EXPECT_EQ(s[1].indices.size(), 51u * 31u);
  EXPECT_NEAR(s[1].extents.x(), 0.050, 1e-6);
  EXPECT_NEAR(s[1].extents.y(), 0.030, 1e-6);
  EXPECT_NEAR(s[1].extents.z(), 0.0, 1e-6);
  EXPECT_TRUE(s[1].part_sized);
  EXPECT_TRUE(s[2].part_sized);
  EXPECT_NEAR(s[2].centroid.z(), 0.02, 1e-6);
  SegmentationConfig bad = BracketConfig(bin);
  bad.part_extents = Eigen::Vector3d(0.01, 0.02, 0.03);  // not sorted
  EXPECT_THROW((void)SegmentCloud(cloud, bad), std::invalid_argument);
}

TEST(Segmentation, SimulatedPilesGivePureSegments) {
  sim::CellConfig config;
  config.part = MakeBuiltInPart("l_bracket");
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  int part_sized = 0, pure = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    ASSERT_TRUE(cell->NewPile(seed).ok());
    const DepthImage image = cell->Capture().value();
    const std::vector<Eigen::Vector3f> cloud = DepthImageToCloud(image);
    // the cloud holds the pixels with a return in row order: their ground-truth part ids
    std::vector<int> truth;
    for (size_t i = 0; i < image.depth.size(); ++i) {
      if (image.depth[i] > 0) truth.push_back(cell->last_frame().object[i]);
    }
    ASSERT_EQ(truth.size(), cloud.size());
    for (const Segment& s : SegmentCloud(cloud, BracketConfig(config.bin))) {
      if (!s.part_sized) continue;
      ++part_sized;
      std::map<int, int> count;
      for (int i : s.indices) ++count[truth[i]];
      int best = 0;
      for (const auto& [id, n] : count) best = std::max(best, id >= 0 ? n : 0);
      pure += best >= 0.9 * s.indices.size();
    }
  }
  // measured: 34 part-sized segments in these five piles, every one at least 90 % one part
  EXPECT_GE(part_sized, 25);
  EXPECT_GE(pure, part_sized * 95 / 100);
}

}  // namespace
}  // namespace binpick::core
