// Forward kinematics worked by hand, and inverse kinematics round trips over seeded random
// configurations.
#include "core/arm_kinematics.h"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/random.h"

namespace binpick::core {
namespace {

TEST(ArmKinematics, ForwardAtZeroIsTheSumOfTheOffsets) {
  const ArmKinematics arm(ArmModel::HiroNxLeftArm());
  const Pose X = arm.Forward(std::vector<double>(6, 0.0));
  // base (-0.42, 0, 0.25) plus the offsets, no rotation before the tool's half turn about x
  EXPECT_TRUE(
      X.translation().isApprox(Eigen::Vector3d(-0.42 + 0.04 + 0.1805 + 0.1495, 0.135 + 0.095,
                                               0.25 + 0.1015 + 0.066 - 0.25 - 0.03 - 0.1335),
                               1e-12));
  EXPECT_TRUE(X.linear().col(2).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));  // approach down
  EXPECT_TRUE(X.linear().col(1).isApprox(-Eigen::Vector3d::UnitY(), 1e-12));
  // turning the first joint by 90° swings the wrist about the shoulder's vertical axis
  std::vector<double> q(6, 0.0);
  q[0] = M_PI / 2;
  const Pose Y = arm.Forward(q);
  const Eigen::Vector3d shoulder(-0.42 + 0.04, 0.135, 0);
  const Eigen::Vector3d r = X.translation() - shoulder, s = Y.translation() - shoulder;
  EXPECT_NEAR(s.x(), -r.y(), 1e-12);
  EXPECT_NEAR(s.y(), r.x(), 1e-12);
  EXPECT_NEAR(s.z(), r.z(), 1e-12);
}

TEST(ArmKinematics, SolveReachesPosesOfRandomConfigurations) {
  const ArmModel model = ArmModel::HiroNxLeftArm();
  const ArmKinematics arm(model);
  Rng rng(17);
  int solved = 0, seeded = 0;
  constexpr int kTrials = 200;
  for (int t = 0; t < kTrials; ++t) {
    std::vector<double> q;
    for (const ArmJoint& j : model.joints) q.push_back(UniformReal(rng, j.lower, j.upper));
    const Pose target = arm.Forward(q);
    if (const auto s = arm.Solve(target)) {
      ++solved;
      const Pose reached = arm.Forward(*s);
      EXPECT_LT((reached.translation() - target.translation()).norm(), 5e-4);
      for (size_t i = 0; i < s->size(); ++i) {
        EXPECT_GE((*s)[i], model.joints[i].lower);
        EXPECT_LE((*s)[i], model.joints[i].upper);
      }
    }
    // from a seed near the true configuration the solver converges (but near singular ones)
    std::vector<double> near = q;
    for (size_t i = 0; i < near.size(); ++i) {
      near[i] = std::clamp(q[i] + UniformReal(rng, -0.05, 0.05), model.joints[i].lower,
                           model.joints[i].upper);
    }
    seeded += arm.Solve(target, near).has_value();
  }
  EXPECT_GE(seeded, kTrials - 2) << seeded;
  // without a seed, the rest pose and its variants find most of them (a 6-DOF arm has up to
  // eight solutions; some lie outside what those seeds reach: 174 of these 200 are found)
  EXPECT_GE(solved, kTrials * 8 / 10) << solved;
}

// KDL's joints cache their last pose in mutable members: solvers sharing one chain across
// threads race. Solve from four threads at once must answer exactly as it does alone.
TEST(ArmKinematics, SolveFromSeveralThreadsAnswersAsAlone) {
  const ArmModel model = ArmModel::HiroNxLeftArm();
  const ArmKinematics arm(model);
  Rng rng(23);
  std::vector<Pose> targets;
  for (int t = 0; t < 64; ++t) {
    std::vector<double> q;
    for (const ArmJoint& j : model.joints) q.push_back(UniformReal(rng, j.lower, j.upper));
    targets.push_back(arm.Forward(q));
  }
  std::vector<std::optional<std::vector<double>>> alone;
  for (const Pose& X : targets) alone.push_back(arm.Solve(X));
  constexpr int kThreads = 4;
  std::vector<std::vector<std::optional<std::vector<double>>>> together(kThreads);
  std::vector<std::thread> pool;
  for (int k = 0; k < kThreads; ++k) {
    pool.emplace_back([&, k] {
      for (int round = 0; round < 3; ++round) {
        together[k].clear();
        for (const Pose& X : targets) together[k].push_back(arm.Solve(X));
      }
    });
  }
  for (std::thread& t : pool) t.join();
  for (int k = 0; k < kThreads; ++k) {
    ASSERT_EQ(together[k].size(), alone.size());
    for (size_t i = 0; i < alone.size(); ++i) {
      EXPECT_EQ(together[k][i], alone[i]) << "thread " << k << ", target " << i;
    }
  }
}

TEST(ArmKinematics, TopDownOverTheBinIsReachableAndFarAwayIsNot) {
  const ArmKinematics arm(ArmModel::HiroNxLeftArm());
  Pose down = Pose::Identity();
  down.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix();
  down.translation() = Eigen::Vector3d(0, 0, 0.16);
  EXPECT_TRUE(arm.Solve(down).has_value());
  down.translation() = Eigen::Vector3d(1.5, 0, 0.16);
  EXPECT_FALSE(arm.Solve(down).has_value());
  EXPECT_THROW((void)arm.Forward(std::vector<double>(5, 0.0)), std::invalid_argument);
}

TEST(ArmKinematics, SolveReachesATargetWhoseRotationIsSlightlyOffOrthonormal) {
  // a grasp on a pose estimated in single precision: its rotation is off orthonormal by ~1e-5
  const ArmKinematics arm(ArmModel::HiroNxLeftArm());
  Pose down = Pose::Identity();
  down.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix() *
                  Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).matrix();
  down.translation() = Eigen::Vector3d(0.01, -0.02, 0.16);
  ASSERT_TRUE(arm.Solve(down).has_value());
  Pose drifted = down;
  drifted.linear()(0, 1) += 3e-5;
  drifted.linear()(2, 0) -= 2e-5;
  ASSERT_GT((drifted.linear() * drifted.linear().transpose() - Eigen::Matrix3d::Identity()).norm(),
            2e-5);
  const auto q = arm.Solve(drifted);
  ASSERT_TRUE(q.has_value());
  const Pose reached = arm.Forward(*q);
  EXPECT_LT((reached.translation() - down.translation()).norm(), 5e-4);
  EXPECT_LT(Eigen::AngleAxisd(reached.linear().transpose() * down.linear()).angle(), 1e-3);
}

}  // namespace
}  // namespace binpick::core
