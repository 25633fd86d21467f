// Segmentation on an analytic cloud and on simulated piles scored against the simulator's
// per-pixel ground truth.
#include "core/perception/segmentation.h"

#include <map>
#include <numeric>
#include <set>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/depth_sensor.h"
#include "core/geometry.h"
#include "core/part_model.h"
#include "core/random.h"
#include "core/sim/simulated_cell.h"
#include "tests/core/perception/piles.h"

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
  return testing::BinSegmentation(bin, Eigen::Vector3d(0.060, 0.040, 0.030));
}

using testing::TruthOfEachPoint;

TEST(Segmentation, SeparatesPartsRemovesTheBoxAndJudgesSize) {
  const sim::BinModel bin;
  std::vector<Eigen::Vector3f> cloud;
  Grid(cloud, -0.085, 0.085, -0.07, 0.07, 0.0);   // the floor
  Grid(cloud, -0.06, -0.01, -0.03, 0.0, 0.008);   // a plate 50 × 30 mm
  Grid(cloud, 0.02, 0.06, 0.01, 0.04, 0.02);      // another 40 × 30 mm
  Grid(cloud, -0.08, 0.08, 0.045, 0.065, 0.03);   // a long bar 160 × 20 mm: too long
  Grid(cloud, 0.07, 0.072, -0.06, -0.058, 0.01);  // a speck of 9 points: noise
  cloud.emplace_back(0.5, 0.5, 0.5);              // outside the box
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

TEST(PrincipalExtents, FitTheLeastRectangleToAnLShapedOutline) {
  // an L-bracket's outline seen from its side: legs of 60 and 40 mm, 8 mm wide, in a plane
  // turned arbitrarily. Its principal axes run across the legs (the box along them is about
  // 66 × 52 mm); the extents are those of the least rectangle, 60 × 40, and no thickness
  std::vector<Eigen::Vector3f> cloud;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  for (int i = 0; i <= 60; ++i) {
    for (int j = 0; j <= 40; ++j) {
      if (i > 8 && j > 8) continue;  // the L: x < 8 mm or y < 8 mm
      cloud.push_back((R * Eigen::Vector3d(i * 1e-3, j * 1e-3, 0) + Eigen::Vector3d(0.1, 0, 0.05))
                          .cast<float>());
    }
  }
  std::vector<int> all(cloud.size());
  std::iota(all.begin(), all.end(), 0);
  const auto [e, mean] = PrincipalExtents(cloud, all);
  // (turns in steps of 3°: within 60 mm × sin 1.5°)
  EXPECT_NEAR(e.x(), 0.060, 0.0016);
  EXPECT_NEAR(e.y(), 0.040, 0.0016);
  EXPECT_NEAR(e.z(), 0.0, 1e-6);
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
    const std::vector<int> truth = TruthOfEachPoint(*cell, image);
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
  // measured: 37 part-sized segments in these five piles, every one at least 90 % one part
  EXPECT_GE(part_sized, 25);
  EXPECT_GE(pure, part_sized * 95 / 100);
}

// A camera 0.6 m above the origin looking straight down.
Pose DownCamera() {
  Pose X_WC = Pose::Identity();
  X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X_WC.translation() = Eigen::Vector3d(0, 0, 0.6);
  return X_WC;
}

Pose At(double x, double y, double z, double yaw = 0) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

// The scene seen by the sensor model from 0.6 m above, noise drawn from `seed`.
DepthFrame RenderFromAbove(const std::vector<PlacedMesh>& scene, uint64_t seed) {
  DepthSensorModel sensor;
  Rng rng(seed);
  return RenderDepth(sensor, DownCamera(), scene, &rng);
}

// Segmentation of bracket-sized parts on a floor at z = 0, without walls.
SegmentationConfig FloorConfig() {
  SegmentationConfig config;
  config.box_inside = {{-0.14, -0.14, 0.0}, {0.14, 0.14, 1}};
  config.part_extents = Eigen::Vector3d(0.060, 0.040, 0.030);
  return config;
}

// The segment each object's pixels mostly fall in, and how many of them; -1 when none.
std::map<int, std::pair<int, int>> SegmentOfEachObject(const DepthFrame& frame,
                                                       const std::vector<Segment>& segments) {
  std::vector<int> object;  // per cloud point
  for (size_t i = 0; i < frame.image.depth.size(); ++i) {
    if (frame.image.depth[i] > 0) object.push_back(frame.object[i]);
  }
  std::map<int, std::map<int, int>> votes;
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices)
      ++votes[object[static_cast<size_t>(i)]][static_cast<int>(s)];
  }
  std::map<int, std::pair<int, int>> out;
  for (const auto& [id, by_segment] : votes) {
    std::pair<int, int> best{-1, 0};
    for (const auto& [s, n] : by_segment) {
      if (n > best.second) best = {s, n};
    }
    out[id] = best;
  }
  return out;
}

TEST(SegmentFrame, SplitsPartsAtDepthStepsAndNarrowGaps) {
  // two plates touching side by side, one 8 mm higher than the other (a depth step), and two
  // blocks touching at the same height with a 1 mm gap between them
  const TriangleMesh low = MakeBoxMesh({0.05, 0.03, 0.008});
  const TriangleMesh high = MakeBoxMesh({0.05, 0.03, 0.016});
  const TriangleMesh block = MakeBoxMesh({0.04, 0.03, 0.02});
  const TriangleMesh floor = MakeBoxMesh({0.3, 0.3, 0.01});
  const std::vector<PlacedMesh> scene = {
      {&floor, At(0, 0, -0.005), -1},
      {&low, At(-0.025, -0.04, 0.004), 0},
      {&high, At(-0.025, -0.01, 0.008), 1},  // touches plate 0 along y = -0.025
      {&block, At(0.03, 0.04, 0.01), 2},
      {&block, At(0.071, 0.04, 0.01), 3},  // 1 mm from block 2
  };
  const DepthFrame frame = RenderFromAbove(scene, 11);
  const SegmentationConfig config = FloorConfig();

  const std::vector<Segment> by_frame = SegmentFrame(frame.image, config);
  const auto where = SegmentOfEachObject(frame, by_frame);
  ASSERT_EQ(where.count(0) + where.count(1) + where.count(2) + where.count(3), 4u);
  // each object mostly in a segment of its own
  std::set<int> segments_used;
  for (int id = 0; id < 4; ++id) {
    EXPECT_GE(where.at(id).first, 0) << "object " << id;
    segments_used.insert(where.at(id).first);
  }
  EXPECT_EQ(segments_used.size(), 4u);
  // the plates' segments are nearly all of their pixels, and part-sized
  for (int id : {0, 1}) {
    const Segment& s = by_frame[static_cast<size_t>(where.at(id).first)];
    EXPECT_GE(where.at(id).second, 0.9 * static_cast<double>(s.indices.size())) << id;
    EXPECT_TRUE(s.part_sized) << id;
  }
  // the cloud's clustering, 3 mm between neighbours, merges the blocks 1 mm apart
  const std::vector<Segment> by_cloud = SegmentCloud(DepthImageToCloud(frame.image), config);
  const auto merged = SegmentOfEachObject(frame, by_cloud);
  EXPECT_EQ(merged.at(2).first, merged.at(3).first);

  SegmentationConfig bad = config;
  bad.smooth_angle = 2;
  try {
    (void)SegmentFrame(frame.image, bad);
    FAIL() << "a smooth angle of 2 rad was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("smooth_angle"), std::string::npos) << e.what();
  }
}

TEST(SegmentFrame, KeepsAnLBracketOnItsSideWhole) {
  // an L-bracket lying on its side shows one L-shaped face: one segment, indices into the cloud
  const PartModel bracket = MakeBuiltInPart("l_bracket");
  Pose on_side = At(0, 0, 0.015);
  on_side.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const TriangleMesh floor = MakeBoxMesh({0.3, 0.3, 0.01});
  const std::vector<PlacedMesh> scene = {{&floor, At(0, 0, -0.005), -1},
                                         {&bracket.mesh, on_side, 0}};
  const DepthFrame frame = RenderFromAbove(scene, 12);
  const SegmentationConfig config = FloorConfig();
  const std::vector<Segment> segments = SegmentFrame(frame.image, config);
  const auto cloud = DepthImageToCloud(frame.image);
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_TRUE(segments[0].part_sized);
  const auto where = SegmentOfEachObject(frame, segments);
  EXPECT_EQ(where.at(0).second, static_cast<int>(segments[0].indices.size()));
  for (const int i : segments[0].indices) {
    EXPECT_GT(cloud[static_cast<size_t>(i)].z(), 0.02f);  // the L face, 30 mm up; no floor
  }
}

TEST(SegmentFrame, ABracketSeenFromSeveralSidesIsPartSized) {
  // brackets tilted every way, alone above the floor: each is one segment, and each is
  // part-sized, though for some the box along their principal axes is larger than the part's
  // (the principal axes of an L seen from several sides run across its legs); the test then
  // tries boxes turned about them
  const PartModel bracket = MakeBuiltInPart("l_bracket");
  int principal_too_large = 0;
  for (int k = 0; k < 8; ++k) {
    Pose X = At(0.0, 0.0, 0.035, 0.4 * k);
    X.linear() =
        X.linear() * Eigen::AngleAxisd(0.5 + 0.3 * k, Eigen::Vector3d(1, 0.5 * k, 0.3).normalized())
                         .toRotationMatrix();
    const DepthFrame frame = RenderFromAbove({{&bracket.mesh, X, 0}}, 40 + k);
    const std::vector<Segment> segments = SegmentFrame(frame.image, FloorConfig());
    ASSERT_EQ(segments.size(), 1u) << k;
    EXPECT_TRUE(segments[0].part_sized) << k << ": extents " << segments[0].extents.transpose();
    const Eigen::Vector3d& e = segments[0].extents;
    const double f = FloorConfig().max_fraction;
    principal_too_large += e.y() > f * 0.040 || e.z() > f * 0.030;
  }
  EXPECT_GE(principal_too_large, 1);  // measured: 2 of the 8 (3 with max_fraction 1.25)
}

TEST(SegmentFrame, SimulatedPilesGiveMorePartsTheirOwnSegment) {
  sim::CellConfig config;
  config.part = MakeBuiltInPart("l_bracket");
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  int own_by_frame = 0, own_by_cloud = 0, part_sized = 0, pure = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    ASSERT_TRUE(cell->NewPile(seed).ok());
    const DepthImage image = cell->Capture().value();
    const std::vector<Eigen::Vector3f> cloud = DepthImageToCloud(image);
    const std::vector<int> truth = TruthOfEachPoint(*cell, image);
    const std::vector<double> visible = cell->VisibleFractions();
    auto own = [&](const std::vector<Segment>& segments, bool count_pure) {
      std::set<int> parts;  // the majority part of each pure part-sized segment
      for (const Segment& s : segments) {
        if (!s.part_sized) continue;
        std::map<int, int> count;
        for (int i : s.indices) ++count[truth[static_cast<size_t>(i)]];
        int best = -1, n = 0;
        for (const auto& [id, c] : count) {
          if (id >= 0 && c > n) best = id, n = c;
        }
        const bool is_pure = n >= 0.9 * static_cast<double>(s.indices.size());
        if (count_pure) part_sized += 1, pure += is_pure;
        if (is_pure) parts.insert(best);
      }
      int k = 0;
      for (const int id : parts) k += visible[static_cast<size_t>(id)] >= 0.5;
      return k;
    };
    own_by_frame += own(SegmentFrame(image, BracketConfig(config.bin)), true);
    own_by_cloud += own(SegmentCloud(cloud, BracketConfig(config.bin)), false);
  }
  // measured: of the half-visible parts in these five piles, 29 have a pure part-sized
  // segment of their own from the frame, 21 from the cloud; 53 of the frame's 55 part-sized
  // segments are pure
  EXPECT_GE(own_by_frame, own_by_cloud + 5);
  EXPECT_GE(pure, part_sized * 90 / 100);
}

}  // namespace
}  // namespace binpick::core
