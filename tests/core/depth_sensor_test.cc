// The simulated depth sensor against analytic scenes: a plane at a known distance, a tilted
// plane at a known incidence angle, occlusion, and the noise's growth with distance squared.
#include "core/depth_sensor.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

// A camera looking straight down from height h: camera z = −world z.
Pose DownFrom(double h) {
  Pose X = Pose::Identity();
  X.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X.translation() = Eigen::Vector3d(0, 0, h);
  return X;
}

DepthSensorModel Small() {
  DepthSensorModel s;
  s.camera = {64, 48, 57.03, 57.03, 31.5, 23.5};
  return s;
}

TEST(DepthSensor, NoiselessPlaneGivesItsDistanceToTheMillimetre) {
  const TriangleMesh floor = MakeBoxMesh({4, 4, 0.1});
  const PlacedMesh placed{&floor, Pose(Eigen::Translation3d(0, 0, -0.05)), 7};
  const DepthFrame f = RenderDepth(Small(), DownFrom(0.8004), {&placed, 1}, nullptr);
  ASSERT_EQ(f.image.depth.size(), 64u * 48u);
  for (size_t i = 0; i < f.image.depth.size(); ++i) {
    EXPECT_EQ(f.image.depth[i], 800) << i;  // 0.8004 m quantised to 1 mm
    EXPECT_EQ(f.object[i], 7);
  }
  // and the back-projected cloud lies on the plane z = 0 to within the quantisation
  for (const Eigen::Vector3f& p : DepthImageToCloud(f.image)) EXPECT_NEAR(p.z(), 0.0004, 1e-6);
}

TEST(DepthSensor, NearerMeshOccludesAndRangeGatesApply) {
  const TriangleMesh floor = MakeBoxMesh({4, 4, 0.1});
  const TriangleMesh block = MakeBoxMesh({0.1, 0.1, 0.1});
  const PlacedMesh scene[] = {{&floor, Pose(Eigen::Translation3d(0, 0, -0.05)), 1},
                              {&block, Pose(Eigen::Translation3d(0, 0, 0.05)), 2}};
  const DepthFrame f = RenderDepth(Small(), DownFrom(0.8), scene, nullptr);
  const size_t centre = 23 * 64 + 31;
  EXPECT_EQ(f.object[centre], 2);
  EXPECT_EQ(f.image.depth[centre], 700);
  EXPECT_EQ(f.object[0], 1);
  EXPECT_EQ(f.image.depth[0], 800);
  // the ray cast of one pixel agrees with the rasteriser
  const TriangleMesh block_C = Transformed(block, DownFrom(0.8).inverse() * scene[1].X_WM);
  EXPECT_NEAR(RayCastPixel(Small().camera, 31, 23, block_C), 0.7, 1e-12);
  // beyond max_range: no return
  DepthSensorModel s = Small();
  s.max_range = 0.75;
  const DepthFrame g = RenderDepth(s, DownFrom(0.8), scene, nullptr);
  EXPECT_EQ(g.image.depth[0], 0);
  EXPECT_EQ(g.object[0], -1);
  EXPECT_EQ(g.image.depth[centre], 700);
}

TEST(DepthSensor, GrazingSurfacesReturnNothing) {
  // a plane tilted by 85° about x: every ray meets it beyond the 80° grazing limit
  const TriangleMesh plate = MakeBoxMesh({0.4, 0.4, 0.001});
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(85 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()).matrix();
  DepthSensorModel s = Small();
  s.camera = {1, 1, 57.03, 57.03, 0, 0};
  const PlacedMesh placed{&plate, X, 3};
  const DepthFrame steep = RenderDepth(s, DownFrom(0.8), {&placed, 1}, nullptr);
  EXPECT_EQ(steep.image.depth[0], 0);
  // tilted by 30°: a return, at the distance along the optical axis
  X.linear() = Eigen::AngleAxisd(30 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()).matrix();
  const PlacedMesh tilted{&plate, X, 3};
  const DepthFrame ok = RenderDepth(s, DownFrom(0.8), {&tilted, 1}, nullptr);
  EXPECT_NEAR(ok.image.depth[0], 800 - 0.0005 / std::cos(30 * std::numbers::pi / 180) * 1000, 1);
  // between grazing_start and grazing_limit the return rate falls: at 72.5° about half come
  X.linear() = Eigen::AngleAxisd(72.5 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()).matrix();
  DepthSensorModel wide = Small();
  const PlacedMesh mid{&plate, X, 3};
  Rng rng(11);
  const DepthFrame half = RenderDepth(wide, DownFrom(0.8), {&mid, 1}, &rng);
  int returns = 0, hits = 0;
  for (size_t i = 0; i < half.image.depth.size(); ++i) {
    // only the pixels whose incidence is near 72.5° (the image centre's columns)
    const double row = std::abs((static_cast<double>(i / 64) - 23.5) / 57.03);
    const double column = std::abs((static_cast<double>(i % 64) - 31.5) / 57.03);
    if (row > 0.02 || column > 0.2) continue;
    ++hits;
    returns += half.image.depth[i] > 0;
  }
  ASSERT_GT(hits, 40);
  EXPECT_NEAR(static_cast<double>(returns) / hits, 0.5, 0.2);
}

TEST(DepthSensor, NoiseGrowsWithDistanceSquaredAndIsSeeded) {
  DepthSensorModel s = Small();
  s.depth_unit = 0.0001;  // fine quantisation, to see the noise itself
  s.noise_coefficient = 0.005;
  const TriangleMesh floor = MakeBoxMesh({40, 40, 0.1});
  const PlacedMesh placed{&floor, Pose(Eigen::Translation3d(0, 0, -0.05)), 1};
  auto stddev = [&](double h, uint64_t seed) {
    Rng rng(seed);
    const DepthFrame f = RenderDepth(s, DownFrom(h), {&placed, 1}, &rng);
    double sum = 0, sq = 0;
    for (uint16_t v : f.image.depth) {
      const double e = v * s.depth_unit - h;
      sum += e, sq += e * e;
    }
    const double n = static_cast<double>(f.image.depth.size());
    EXPECT_NEAR(sum / n, 0, 3 * 0.005 * h * h / std::sqrt(n) + s.depth_unit);
    return std::sqrt(sq / n - (sum / n) * (sum / n));
  };
  const double near = stddev(1.0, 5), far = stddev(2.0, 5);
  EXPECT_NEAR(near, 0.005, 0.0006);
  EXPECT_NEAR(far / near, 4.0, 0.5);
  Rng a(9), b(9);
  EXPECT_EQ(RenderDepth(s, DownFrom(1), {&placed, 1}, &a).image.depth,
            RenderDepth(s, DownFrom(1), {&placed, 1}, &b).image.depth);
}

TEST(DepthSensor, BadModelsAreNamed) {
  DepthSensorModel s;
  s.min_range = 2, s.max_range = 1;
  EXPECT_THROW((void)RenderDepth(s, Pose::Identity(), {}, nullptr), std::invalid_argument);
  const PlacedMesh null_mesh{nullptr, Pose::Identity(), 4};
  EXPECT_THROW((void)RenderDepth(DepthSensorModel{}, Pose::Identity(), {&null_mesh, 1}, nullptr),
               std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
