// The grasp planner: the separating-axis test, the stability index worked by hand, and the
// database of a box, whose antipodal grasps are known in advance.
#include "core/grasp_planner.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/swept_volume.h"

namespace binpick::core {
namespace {

using Eigen::Vector3d;

TEST(TriangleIntersectsBox, SeparatingAxesCases) {
  const Box unit{{-1, -1, -1}, {1, 1, 1}};
  // inside, crossing a face, clearly apart
  EXPECT_TRUE(TriangleIntersectsBox({0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, unit));
  EXPECT_TRUE(TriangleIntersectsBox({0, 0, 0}, {3, 0, 0}, {0, 3, 0}, unit));
  EXPECT_FALSE(TriangleIntersectsBox({2, 2, 2}, {3, 2, 2}, {2, 3, 2}, unit));
  // a big triangle whose plane cuts the box although no vertex is near it
  EXPECT_TRUE(TriangleIntersectsBox({-10, -10, 0}, {10, -10, 0}, {0, 10, 0}, unit));
  // its plane misses the box: parallel at z = 1.5
  EXPECT_FALSE(TriangleIntersectsBox({-10, -10, 1.5}, {10, -10, 1.5}, {0, 10, 1.5}, unit));
  // near a corner, separated only by an edge-cross-edge axis: the triangle's vertices lie
  // beyond the corner's diagonal plane x + y = 2.2 and every face axis overlaps
  EXPECT_FALSE(TriangleIntersectsBox({1.2, 1.0, -5}, {1.0, 1.2, -5}, {1.1, 1.1, 5}, unit));
  EXPECT_TRUE(TriangleIntersectsBox({0.9, 1.0, -5}, {1.0, 0.9, -5}, {0.95, 0.95, 5}, unit));
}

TEST(GravitySafetyFactor, WorkedByHand) {
  GraspPlannerConfig c;
  c.gravity_cone = 0;  // gravity along +z_G only
  const double mass = 0.1, mu = 0.8, rho = 0.004, width = 0.03, w = mass * c.gravity;
  // centre of mass on the grasp axis: each finger carries half the weight, no torque
  EXPECT_NEAR(GravitySafetyFactor({0, 0, 0.1}, 0.1, width, mass, mu, rho, c),
              2 * mu * c.grip_force / w, 1e-9);
  // 10 mm off along x: the weight twists the part about the axis, τ_y = 0.01·w
  const double e = 0.01;
  const double demand = (w / 2) / (mu * c.grip_force) + (e * w / 2) / (mu * rho * c.grip_force);
  EXPECT_NEAR(GravitySafetyFactor({e, 0, 0.1}, 0.1, width, mass, mu, rho, c), 1 / demand, 1e-9);
  // 10 mm off along z (towards the tip): τ = r × f = 0, the weight is in line
  EXPECT_NEAR(GravitySafetyFactor({0, 0, 0.11}, 0.1, width, mass, mu, rho, c),
              2 * mu * c.grip_force / w, 1e-9);
  // a wider cone of gravity directions can only lower the factor
  GraspPlannerConfig wide;
  EXPECT_LT(GravitySafetyFactor({e, 0, 0.1}, 0.1, width, mass, mu, rho, wide), 1 / demand);
}

PartModel BoxPart(const Vector3d& size) {
  PartModel p;
  p.name = "box";
  p.mesh = MakeBoxMesh(size);
  PartPiece piece;
  piece.size = size;
  p.pieces.push_back(piece);
  return p;
}

TEST(PlanGrasps, BoxGraspsAreAntipodalCollisionFreeAndSpanItsSides) {
  GripperModel g;
  const PartModel box = BoxPart({0.02, 0.03, 0.08});
  GraspPlannerConfig c;
  Rng rng(3);
  const std::vector<PlannedGrasp> grasps = PlanGrasps(box, g, c, rng);
  ASSERT_EQ(grasps.size(), 170u);
  int across_x = 0, across_y = 0;
  for (size_t i = 0; i < grasps.size(); ++i) {
    const PlannedGrasp& pg = grasps[i];
    // the 80 mm side is wider than the preshape: only the 20 and 30 mm sections are grasped
    const bool x = std::abs(pg.width - 0.02) < 1e-9, y = std::abs(pg.width - 0.03) < 1e-9;
    EXPECT_TRUE(x || y) << "grasp " << i << " width " << pg.width;
    across_x += x, across_y += y;
    // y_G lies along the box axis it spans, and the contacts are on opposite faces
    const Vector3d axis = pg.record.X_OG.linear().col(1);
    EXPECT_NEAR(std::abs(axis[x ? 0 : 1]), 1.0, 1e-9);
    EXPECT_NEAR((pg.contact_plus_O - pg.contact_minus_O).norm(), pg.width, 1e-9);
    // the contacts sit on the finger pads, between root and tip
    const Pose X_GO = pg.record.X_OG.inverse();
    const Vector3d c_G = X_GO * ((pg.contact_plus_O + pg.contact_minus_O) / 2);
    EXPECT_NEAR(c_G.x(), 0, 1e-9);
    EXPECT_NEAR(c_G.y(), 0, 1e-9);
    EXPECT_GE(c_G.z(), g.finger_base_z);
    EXPECT_LE(c_G.z(), g.tip_z());
    // no collision of the gripper with the box, and the joint angles give the width
    EXPECT_FALSE(GripperCollidesWithMesh(g, pg.record.X_OG, pg.width, box.mesh));
    EXPECT_NEAR(g.OpeningFromJointAngles(pg.record.finger_joint_angles), pg.width, 1e-9);
    if (i > 0) {
      EXPECT_LE(pg.record.stability, grasps[i - 1].record.stability);
    }
  }
  EXPECT_GT(across_x, 10);
  EXPECT_GT(across_y, 10);
  // the same seed gives the same database
  Rng again(3);
  const std::vector<PlannedGrasp> twice = PlanGrasps(box, g, c, again);
  ASSERT_EQ(twice.size(), grasps.size());
  for (size_t i = 0; i < grasps.size(); ++i) {
    EXPECT_EQ(twice[i].record.X_OG.matrix(), grasps[i].record.X_OG.matrix());
  }
}

TEST(PlanGrasps, ACollidingGraspIsSeenAsOne) {
  GripperModel g;
  const PartModel box = BoxPart({0.02, 0.03, 0.08});
  // the fingers straddle the 20 mm side, but the palm sits 5 mm inside the box's top
  Pose X_OG = Pose::Identity();
  X_OG.linear().col(0) = Vector3d::UnitX().cross(-Vector3d::UnitZ());  // x = y × z
  X_OG.linear().col(1) = Vector3d::UnitX();
  X_OG.linear().col(2) = -Vector3d::UnitZ();
  X_OG.translation() = Vector3d(0, 0, 0.04 + g.finger_base_z - 0.005);
  EXPECT_TRUE(GripperCollidesWithMesh(g, X_OG, 0.02, box.mesh));
  // lifted 10 mm, the palm clears the top, and the fingers still reach down its sides
  X_OG.translation().z() += 0.010;
  EXPECT_FALSE(GripperCollidesWithMesh(g, X_OG, 0.02, box.mesh));
  // closing on 18 mm would push the fingers into the 20 mm box
  EXPECT_TRUE(GripperCollidesWithMesh(g, X_OG, 0.018, box.mesh));
}

TEST(PlanGrasps, BuiltInPartsGetAFullDatabase) {
  GripperModel g;
  for (const std::string& name : BuiltInPartNames()) {
    Rng rng(1);
    const auto grasps = PlanGrasps(MakeBuiltInPart(name), g, GraspPlannerConfig{}, rng);
    EXPECT_EQ(grasps.size(), 170u) << name;
    for (const PlannedGrasp& pg : grasps) {
      EXPECT_GT(pg.record.stability, 0) << name;
      EXPECT_LE(pg.width, g.preshape_opening - GraspPlannerConfig{}.clearance + 1e-12);
    }
  }
}

}  // namespace
}  // namespace binpick::core
