#include "core/swept_volume.h"

#include <gtest/gtest.h>

#include "tests/core/test_fixtures.h"

namespace binpick::core {
namespace {

using testing::kGraspOpening;
using testing::RoundGripper;

class SweptVolumeTest : public ::testing::Test {
 protected:
  SweptVolume volume_{RoundGripper(), 0.06, kGraspOpening};
};

TEST_F(SweptVolumeTest, BoxesMatchTheDefinition) {
  const Box& a = volume_.approach_box(Finger::kPlusY);
  EXPECT_TRUE(a.lo.isApprox(Eigen::Vector3d(-0.01, 0.03, 0.05)));
  EXPECT_TRUE(a.hi.isApprox(Eigen::Vector3d(0.01, 0.04, 0.14)));
  const Box& c = volume_.closing_box(Finger::kMinusY);
  EXPECT_TRUE(c.lo.isApprox(Eigen::Vector3d(-0.01, -0.04, 0.10)));
  EXPECT_TRUE(c.hi.isApprox(Eigen::Vector3d(0.01, -0.015, 0.14)));
  EXPECT_DOUBLE_EQ(volume_.bottom_z(), 0.14);
}

TEST_F(SweptVolumeTest, PointOnInnerFaceAtGraspHasZeroD) {
  const auto v = volume_.Classify({0.0, 0.015, 0.12});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->finger, Finger::kPlusY);
  EXPECT_NEAR(v->d, 0.0, 1e-12);
  EXPECT_NEAR(v->h, 0.02, 1e-12);
}

TEST_F(SweptVolumeTest, PointOnInnerFaceAtPreshapeAboveClosingSweepHasZeroD) {
  // z = 0.07 is swept only during the approach, whose inner face is the preshape one
  const auto v = volume_.Classify({0.0, -0.03, 0.07});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->finger, Finger::kMinusY);
  EXPECT_NEAR(v->d, 0.0, 1e-12);
  EXPECT_NEAR(v->h, 0.07, 1e-12);
}

TEST_F(SweptVolumeTest, PointAtBottomHasZeroH) {
  const auto v = volume_.Classify({0.005, 0.034, 0.14});
  ASSERT_TRUE(v);
  EXPECT_NEAR(v->h, 0.0, 1e-12);
  EXPECT_NEAR(v->d, 0.006, 1e-12);  // nearer boundary is the outer face at 0.04
}

TEST_F(SweptVolumeTest, DIsDistanceToNearerYBoundaryOfTheUnion) {
  // in the closing range the y extent is [0.015, 0.04]
  const auto v = volume_.Classify({0.0, 0.027, 0.11});
  ASSERT_TRUE(v);
  EXPECT_NEAR(v->d, 0.012, 1e-12);
  EXPECT_NEAR(v->h, 0.03, 1e-12);
  // in the approach-only range the y extent is [0.03, 0.04]
  const auto w = volume_.Classify({0.0, 0.032, 0.08});
  ASSERT_TRUE(w);
  EXPECT_NEAR(w->d, 0.002, 1e-12);
}

TEST_F(SweptVolumeTest, MarginBandIsInsideWithClampedDistances) {
  // 1.5 mm beyond the inner face at the grasp: inside the 2 mm margin, d clamps to 0
  const auto in_y = volume_.Classify({0.0, 0.0135, 0.12});
  ASSERT_TRUE(in_y);
  EXPECT_EQ(in_y->d, 0.0);
  // 2.5 mm beyond: outside
  EXPECT_FALSE(volume_.Classify({0.0, 0.0125, 0.12}));
  // beyond the bottom face: h clamps to 0 inside the margin, outside past it
  const auto in_z = volume_.Classify({0.0, 0.03, 0.1415});
  ASSERT_TRUE(in_z);
  EXPECT_EQ(in_z->h, 0.0);
  EXPECT_FALSE(volume_.Classify({0.0, 0.03, 0.1425}));
  // along x, past the finger's width
  EXPECT_TRUE(volume_.Classify({0.0115, 0.03, 0.12}));
  EXPECT_FALSE(volume_.Classify({0.0125, 0.03, 0.12}));
  // behind the approach pose
  EXPECT_TRUE(volume_.Classify({0.0, 0.035, 0.0485}));
  EXPECT_FALSE(volume_.Classify({0.0, 0.035, 0.0475}));
}

TEST_F(SweptVolumeTest, PointsOutsideBothFingersAreNotClassified) {
  EXPECT_FALSE(volume_.Classify({0.0, 0.0, 0.12}));    // between the fingers
  EXPECT_FALSE(volume_.Classify({0.0, 0.045, 0.12}));  // outside the outer face
  EXPECT_FALSE(
      volume_.Classify({0.0, 0.02, 0.07}));  // inside the preshape opening, above the closing sweep
}

TEST(SweptVolume, OverlappingMarginsGoToTheFingerOnThePointsSide) {
  const SweptVolume closed(RoundGripper(), 0.06, 0.001);  // fingers 1 mm apart
  const auto v = closed.Classify({0.0, 0.0002, 0.12});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->finger, Finger::kPlusY);
  const auto w = closed.Classify({0.0, -0.0002, 0.12});
  ASSERT_TRUE(w);
  EXPECT_EQ(w->finger, Finger::kMinusY);
}

TEST(SweptVolume, RejectsBadOpenings) {
  EXPECT_THROW(SweptVolume(RoundGripper(), 0.06, 0.07), std::invalid_argument);
  EXPECT_THROW(SweptVolume(RoundGripper(), 0.06, -0.01), std::invalid_argument);
  EXPECT_THROW(SweptVolume(RoundGripper(), NAN, 0.01), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
