#include "core/synthetic_scenes.h"

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

TEST(SyntheticScenes, SameSeedSameTrial) {
  const GripperModel gripper;
  Rng a(5);
  Rng b(5);
  const SyntheticTrial ta = MakeSyntheticTrial(gripper, SyntheticSceneConfig{}, a);
  const SyntheticTrial tb = MakeSyntheticTrial(gripper, SyntheticSceneConfig{}, b);
  EXPECT_EQ(ta.cloud_W, tb.cloud_W);
  EXPECT_EQ(ta.label, tb.label);
  EXPECT_TRUE(ta.grasp.X_WG.isApprox(tb.grasp.X_WG));
}

TEST(SyntheticScenes, TopSurfaceOfABox) {
  SceneBox box;
  box.size = {0.1, 0.1, 0.04};
  box.X_WB.translation() = Eigen::Vector3d(0, 0, 0.02);
  EXPECT_NEAR(*TopSurfaceHeight({box}, 0.01, 0.02), 0.04, 1e-12);
  EXPECT_FALSE(TopSurfaceHeight({box}, 0.2, 0.0));
  // tilted 45 degrees about x: the top ridge is at the centre height + half the diagonal
  box.X_WB.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  box.size = {0.1, 0.02, 0.02};
  box.X_WB.translation() = Eigen::Vector3d(0, 0, 0.1);
  EXPECT_NEAR(*TopSurfaceHeight({box}, 0.0, 0.0), 0.1 + 0.01 * std::sqrt(2.0), 1e-9);
}

TEST(SyntheticScenes, GraspFrameFollowsTheConvention) {
  const GripperModel gripper;
  Rng rng(1);
  const SyntheticTrial t = MakeSyntheticTrial(gripper, SyntheticSceneConfig{}, rng);
  // approach straight down, closing along world y, x = y × z
  const Eigen::Matrix3d R = t.grasp.X_WG.linear();
  EXPECT_TRUE(R.col(2).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(R.col(1).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(R.col(0).isApprox(R.col(1).cross(R.col(2))));
  EXPECT_NEAR(t.grasp.grasp_opening, t.target.size.y(), 1e-12);
}

TEST(SyntheticScenes, BothLabelsOccurAndNoiseIsBounded) {
  const GripperModel gripper;
  Rng rng(2);
  int success = 0;
  int flipped = 0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    const SyntheticTrial t = MakeSyntheticTrial(gripper, SyntheticSceneConfig{}, rng);
    success += t.label > 0;
    flipped += t.label != t.rule_label;
  }
  EXPECT_GT(success, n / 4);
  EXPECT_LT(success, 3 * n / 4);
  EXPECT_GT(flipped, 5);  // about 5 % of 400
  EXPECT_LT(flipped, 45);
}

}  // namespace
}  // namespace binpick::core
