// Emptying a bin on analytic cases: which grasps count as the same, how much of a frame a pick
// changed, and the cycle time of a pick's path for the arm's speeds.
#include "core/bin_clearing.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

Grasp At(const Eigen::Vector3d& p, double yaw, double tilt = 0) {
  Grasp g;
  g.X_WG = Pose::Identity();
  g.X_WG.translation() = p;
  g.X_WG.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()))
                        .matrix();
  return g;
}

TEST(BinClearingTest, NearGraspsAreWithinTheNeighbourhoodModuloTheFingerSwap) {
  const Grasp a = At({0.1, 0.0, 0.05}, 0.3);
  EXPECT_TRUE(NearGrasp(a, a));
  EXPECT_TRUE(NearGrasp(a, At({0.108, 0.0, 0.05}, 0.3)));       // 8 mm apart
  EXPECT_FALSE(NearGrasp(a, At({0.112, 0.0, 0.05}, 0.3)));      // 12 mm
  EXPECT_TRUE(NearGrasp(a, At({0.1, 0.0, 0.05}, 0.3 + 0.2)));   // 11.5° about the approach
  EXPECT_FALSE(NearGrasp(a, At({0.1, 0.0, 0.05}, 0.3 + 0.4)));  // 23°
  // the fingers swapped: turned by π about the approach axis is the same grasp
  EXPECT_TRUE(NearGrasp(a, At({0.1, 0.0, 0.05}, 0.3 + std::numbers::pi)));
  EXPECT_TRUE(NearGrasp(a, At({0.1, 0.0, 0.05}, 0.3 + std::numbers::pi - 0.1)));
  // tilted away from the approach: another grasp however it is turned
  EXPECT_FALSE(NearGrasp(a, At({0.1, 0.0, 0.05}, 0.3, 0.5)));
  const std::vector<Grasp> failed = {At({0.0, 0.0, 0.05}, 0), a};
  EXPECT_TRUE(NearAnyGrasp(At({0.1, 0.005, 0.05}, 0.3), failed));
  EXPECT_FALSE(NearAnyGrasp(At({0.05, 0.0, 0.05}, 0.0), failed));
  EXPECT_THROW(NearGrasp(a, a, {-0.01, 0.2}), std::invalid_argument);
  EXPECT_THROW(NearGrasp(a, a, {0.01, std::nan("")}), std::invalid_argument);
}

// a frame looking straight down from 0.6 m at a floor, with a 40 × 40 px block 10 mm high
DepthImage Frame(int block_col, int block_row, uint16_t floor_mm = 600) {
  DepthImage f;
  f.camera.width = 160;
  f.camera.height = 120;
  f.camera.fx = f.camera.fy = 140;
  f.camera.cx = 79.5;
  f.camera.cy = 59.5;
  f.X_WC = Pose::Identity();
  f.X_WC.translation() = Eigen::Vector3d(0, 0, 0.6);
  f.X_WC.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).matrix();
  f.depth.assign(static_cast<size_t>(f.camera.width * f.camera.height), floor_mm);
  for (int r = block_row; r < block_row + 40; ++r) {
    for (int c = block_col; c < block_col + 40; ++c)
      f.depth[static_cast<size_t>(r * f.camera.width + c)] = static_cast<uint16_t>(floor_mm - 10);
  }
  return f;
}

TEST(BinClearingTest, RegionChangeCountsThePixelsAroundTheGraspThatMoved) {
  const DepthImage before = Frame(60, 40);
  const PileChangeThresholds t;  // 50 mm around the grasp, 3 mm, 5 %
  const Eigen::Vector3d centre(0, 0, 0.01);
  const DepthChange same = RegionChange(before, before, centre, t);
  EXPECT_GT(same.pixels, 300);  // 50 mm at 0.6 m, 140 px focal length: r ≈ 11.7 px, ≈ 430 px
  EXPECT_EQ(same.changed, 0);
  // 2 mm everywhere (under the tolerance) is the same pile
  DepthImage shifted = before;
  for (uint16_t& d : shifted.depth) d = static_cast<uint16_t>(d + 2);
  EXPECT_EQ(RegionChange(before, shifted, centre, t).changed, 0);
  // the block gone from the grasp's region: the region changed
  const DepthChange moved = RegionChange(before, Frame(0, 0), centre, t);
  EXPECT_GT(moved.fraction(), t.max_changed_fraction);
  // a change far from the grasp does not count
  DepthImage far = before;
  for (int c = 0; c < 20; ++c) far.depth[static_cast<size_t>(c)] = 0;
  EXPECT_EQ(RegionChange(before, far, centre, t).changed, 0);
  // pixels without a return in the later frame changed
  DepthImage lost = before;
  lost.depth[static_cast<size_t>(60 * 160 + 80)] = 0;
  EXPECT_EQ(RegionChange(before, lost, centre, t).changed, 1);
  DepthImage other = before;
  other.X_WC.translation().x() += 0.01;
  EXPECT_THROW(RegionChange(before, other, centre, t), std::invalid_argument);
}

TEST(BinClearingTest, FreeMovesFollowATrapezoidalProfile) {
  ArmClass arm;  // 1 m/s, 2.5 m/s², 0.05 s settle
  EXPECT_EQ(FreeMoveSeconds(arm, 0), 0);
  // 1 m: 0.4 s up to speed and 0.4 s down over 0.4 m, 0.6 m at 1 m/s
  EXPECT_NEAR(FreeMoveSeconds(arm, 1.0), 0.4 + 0.6 + 0.4 + 0.05, 1e-12);
  // 0.1 m never reaches 1 m/s: a triangle, 2 sqrt(d / a)
  EXPECT_NEAR(FreeMoveSeconds(arm, 0.1), 2 * std::sqrt(0.1 / 2.5) + 0.05, 1e-12);
  arm.tool_speed = 0;
  EXPECT_THROW(FreeMoveSeconds(arm, 1.0), std::invalid_argument);
}

TEST(BinClearingTest, ACycleIsTheArmsPathAndTheCaptureThePathDoesNotHide) {
  ArmClass arm;
  arm.place_W = Eigen::Vector3d(0.5, 0, 0.25);
  PickPath path;
  path.approach_W = Eigen::Vector3d(0, 0, 0.25);  // 0.5 m from the station
  path.lifted_W = Eigen::Vector3d(0, 0, 0.25);
  path.carried_W = Eigen::Vector3d(0.3, 0, 0.25);  // 0.2 m from it
  path.approach = 1.0;
  path.close = 0.65;
  path.lift = 0.6;
  path.carry = 1.0;
  const double to_grasp = FreeMoveSeconds(arm, 0.5);
  const double to_station = FreeMoveSeconds(arm, 0.2);
  const CycleTime ok = PickCycleTime(arm, path);
  EXPECT_NEAR(ok.approach, to_grasp + 1.0, 1e-12);
  EXPECT_NEAR(ok.close, 0.65, 1e-12);
  EXPECT_NEAR(ok.lift, 0.6, 1e-12);
  EXPECT_NEAR(ok.transfer, 1.0 + to_station + arm.release, 1e-12);
  EXPECT_EQ(ok.back, 0);  // the next pick starts at the station
  EXPECT_NEAR(ok.capture, std::max(0.0, arm.capture - to_station - arm.release), 1e-12);
  // nothing in the hand after the lift: no carry, straight back
  path.empty_after_lift = true;
  const CycleTime empty = PickCycleTime(arm, path);
  EXPECT_EQ(empty.transfer, 0);
  EXPECT_NEAR(empty.back, to_grasp, 1e-12);
  EXPECT_LT(empty.total(), ok.total());
  // the collision stop: backed out as slowly as it went in, no closing or lift
  path.empty_after_lift = false;
  path.stopped = true;
  path.approach = 0.4;
  const CycleTime stopped = PickCycleTime(arm, path);
  EXPECT_EQ(stopped.close + stopped.lift + stopped.transfer, 0);
  EXPECT_NEAR(stopped.approach, to_grasp + 0.4, 1e-12);
  EXPECT_NEAR(stopped.back, 0.4 + to_grasp, 1e-12);
  // a slow camera shows through
  arm.capture = 5.0;
  EXPECT_NEAR(PickCycleTime(arm, path).capture, 5.0 - to_grasp, 1e-12);
}

}  // namespace
}  // namespace binpick::core
