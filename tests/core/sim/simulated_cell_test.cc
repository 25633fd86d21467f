// The simulated cell: determinism, a clean grasp that holds, a grasp blocked by a neighbour.
#include "core/sim/simulated_cell.h"

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/grasp_planner.h"
#include "core/part_model.h"
#include "storage/cloud_io.h"
#include "tests/test_dir.h"

namespace binpick::sim {
namespace {

using core::Pose;
using Eigen::Vector3d;

CellConfig BracketCell(int parts) {
  CellConfig config;
  config.part = core::MakeBuiltInPart("l_bracket");
  config.num_parts = parts;
  return config;
}

std::unique_ptr<SimulatedCell> Make(const CellConfig& config) {
  auto cell = SimulatedCell::Create(config);
  EXPECT_TRUE(cell.ok()) << cell.error();
  return std::move(cell).value();
}

// An L-bracket lying on its base plate (plate z in O is [-0.020, -0.012]) at (x, y) on the floor.
Pose FlatBracket(double x, double y) {
  Pose X = Pose::Identity();
  X.translation() = Vector3d(x, y, 0.020);
  return X;
}

// A top-down grasp across the plate's 30 mm width at x, fingertips 1 mm above the floor.
core::PickRequest AcrossPlate(const core::GripperModel& g, double x, double y, int target) {
  core::PickRequest r;
  r.grasp.X_WG.linear().col(0) = -Vector3d::UnitX();
  r.grasp.X_WG.linear().col(1) = Vector3d::UnitY();
  r.grasp.X_WG.linear().col(2) = -Vector3d::UnitZ();
  r.grasp.X_WG.translation() = Vector3d(x, y, 0.001 + g.tip_z());
  r.grasp.preshape_opening = g.preshape_opening;
  r.grasp.grasp_opening = 0.030;
  r.target = target;
  return r;
}

TEST(SimulatedCell, ContactBuffersGrowWithThePilesPieces) {
  // the built-in parts' piles keep MuJoCo's 300 contacts; a pile of nine parts of 24 boxes
  // (216 pieces) gets 300 for each 40 pieces
  CellConfig config = BracketCell(9);
  EXPECT_NE(CellMjcf(config, {}, "").find("njmax=\"1200\" nconmax=\"300\""), std::string::npos);
  const core::PartPiece piece = config.part.pieces[0];
  config.part.pieces.assign(24, piece);
  EXPECT_NE(CellMjcf(config, {}, "").find("njmax=\"7200\" nconmax=\"1800\""), std::string::npos);
}

TEST(SimulatedCell, SameSeedSamePileFrameAndOutcome) {
  const CellConfig config = BracketCell(9);
  auto a = Make(config);
  auto b = Make(config);
  ASSERT_TRUE(a->NewPile(42).ok());
  ASSERT_TRUE(b->NewPile(42).ok());
  const auto pa = a->PartPoses(), pb = b->PartPoses();
  ASSERT_EQ(pa.size(), 9u);
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].matrix(), pb[i].matrix()) << "part " << i;
  }
  const auto fa = a->Capture(), fb = b->Capture();
  ASSERT_TRUE(fa.ok() && fb.ok());
  EXPECT_EQ(fa.value().depth, fb.value().depth);
  // a second capture of the same pile draws fresh noise, identically in both cells
  const auto fa2 = a->Capture(), fb2 = b->Capture();
  EXPECT_NE(fa.value().depth, fa2.value().depth);
  EXPECT_EQ(fa2.value().depth, fb2.value().depth);
  // the same pick on both gives the same outcome, contacts and all
  core::PickRequest r =
      AcrossPlate(config.gripper, pa[4].translation().x(), pa[4].translation().y(), 4);
  r.grasp.X_WG.translation().z() = pa[4].translation().z() + 0.11;
  const auto oa = a->Execute(r), ob = b->Execute(r);
  ASSERT_TRUE(oa.ok() && ob.ok());
  EXPECT_EQ(oa.value().result, ob.value().result);
  EXPECT_EQ(oa.value().final_opening, ob.value().final_opening);
  ASSERT_EQ(oa.value().contacts.size(), ob.value().contacts.size());
  for (size_t i = 0; i < oa.value().contacts.size(); ++i) {
    EXPECT_EQ(oa.value().contacts[i].part, ob.value().contacts[i].part);
    EXPECT_EQ(oa.value().contacts[i].time, ob.value().contacts[i].time);
  }
  // a different seed makes a different pile
  ASSERT_TRUE(b->NewPile(43).ok());
  EXPECT_NE(b->PartPoses()[0].matrix(), pa[0].matrix());
}

TEST(SimulatedCell, PileSettlesInsideTheBin) {
  auto cell = Make(BracketCell(9));
  for (uint64_t seed : {1u, 2u, 3u}) {
    ASSERT_TRUE(cell->NewPile(seed).ok());
    const std::vector<bool> in = cell->PartsInBin();
    EXPECT_EQ(std::count(in.begin(), in.end(), true), 9) << "seed " << seed;
    // settled before the time limit
    EXPECT_LT(cell->timings().settle_steps, 3000) << "seed " << seed;
    // resting: nothing left moving once settled
    for (const Pose& X : cell->PartPoses()) EXPECT_LT(X.translation().z(), 0.15);
  }
}

TEST(SimulatedCell, CleanGraspOfAnIsolatedPartHoldsThroughLiftAndTransfer) {
  auto cell = Make(BracketCell(1));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, 0.0)}, 7, true).ok());
  const Pose before = cell->PartPoses()[0];
  EXPECT_LT((before.translation() - Vector3d(0.01, 0, 0.02)).norm(), 1e-3);
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, 0.0, 0));
  ASSERT_TRUE(out.ok()) << out.error();
  EXPECT_TRUE(out.value().success) << core::PickResultName(out.value().result);
  ASSERT_TRUE(out.value().slip.has_value());
  EXPECT_LT(*out.value().slip, 0.005);
  EXPECT_TRUE(out.value().contacts.empty());
  // the fingers stopped on the plate's 30 mm width
  EXPECT_NEAR(out.value().final_opening, 0.030, 0.002);
  // afterwards the part is set aside: the bin is empty
  EXPECT_FALSE(cell->PartsInBin()[0]);
}

TEST(SimulatedCell, CleanGraspsOfAStandingShaftHoldItsLineContacts) {
  // a flat pad on a cylinder touches along a line; the finger is a grid of boxes so that MuJoCo
  // (one contact point per convex pair) holds it at several points. Every near-vertical grasp
  // of the database whose fingers clear the floor must hold with little slip.
  CellConfig config = BracketCell(1);
  config.part = core::MakeBuiltInPart("flanged_shaft");
  auto cell = Make(config);
  Pose standing = Pose::Identity();
  standing.translation() = Vector3d(0, 0, 0.035);  // on its flange
  ASSERT_TRUE(cell->SetPile({standing}, 3, true).ok());
  const Pose rest = cell->PartPoses()[0];
  core::Rng rng(1);
  const auto db = core::PlanGrasps(config.part, config.gripper, core::GraspPlannerConfig{}, rng);
  const core::Box floor = config.bin.Pieces()[0];
  const core::TriangleMesh floor_mesh = core::Transformed(
      core::MakeBoxMesh(floor.Size()), Pose(Eigen::Translation3d((floor.lo + floor.hi) / 2)));
  const core::TriangleMesh bin_mesh = config.bin.Mesh();
  int tried = 0, held = 0, near_wall = 0;
  for (size_t i = 0; i < db.size(); ++i) {
    const Pose X_WG = rest * db[i].record.X_OG;
    if (X_WG.linear().col(2).z() > -0.7) continue;  // within 45° of straight down
    if (core::GripperCollidesWithMesh(config.gripper, X_WG, db[i].width, floor_mesh)) continue;
    // the hand must also stay clear of the walls on its approach, as the pipeline's box check
    // demands (a wall met on the way is a collision the cell's collision stop ends)
    if (core::GripperCollidesWithMesh(config.gripper, X_WG, db[i].width, bin_mesh)) {
      ++near_wall;
      continue;
    }
    cell->RestorePile();
    const auto out = cell->Execute({{X_WG, config.gripper.preshape_opening, db[i].width}, 0});
    ASSERT_TRUE(out.ok()) << out.error();
    ++tried;
    held += out.value().success;
    if (out.value().slip) {
      EXPECT_LT(*out.value().slip, 0.005) << "grasp " << i;
    }
  }
  EXPECT_GE(tried, 20);
  EXPECT_GE(held, tried - 1);
  EXPECT_LE(near_wall, 3);
}

TEST(SimulatedCell, FingerLandingOnABlockedNeighbourFails) {
  auto cell = Make(BracketCell(2));
  // the neighbour lies flat beside the target's +y edge, 2 mm away: the +y finger comes down
  // on its plate, which the floor does not let go lower
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, -0.02), FlatBracket(0.01, 0.012)}, 7, true).ok());
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, -0.02, 0));
  ASSERT_TRUE(out.ok()) << out.error();
  EXPECT_FALSE(out.value().success);
  bool blocked_finger_touched = false;
  for (const core::FingerContact& c : out.value().contacts) {
    if (c.finger == 1 && c.part == 1 && c.phase == core::PickPhase::kApproach) {
      blocked_finger_touched = true;
    }
  }
  EXPECT_TRUE(blocked_finger_touched);
  // the same grasp without the neighbour succeeds: the neighbour made the difference
  auto alone = Make(BracketCell(2));
  ASSERT_TRUE(alone->SetPile({FlatBracket(0.01, -0.02)}, 7, true).ok());
  const auto clean = alone->Execute(AcrossPlate(alone->gripper(), 0.02, -0.02, 0));
  ASSERT_TRUE(clean.ok());
  EXPECT_TRUE(clean.value().success) << core::PickResultName(clean.value().result);
}

TEST(SimulatedCell, ABlockedFingerReportsItsForceTheNeighboursMoveAndTheTargetsPush) {
  auto cell = Make(BracketCell(2));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, -0.02), FlatBracket(0.01, 0.012)}, 7, true).ok());
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, -0.02, 0));
  ASSERT_TRUE(out.ok()) << out.error();
  const core::PickOutcome& o = out.value();
  ASSERT_TRUE(o.target_push);
  const core::FingerContact* landed = nullptr;
  for (const core::FingerContact& c : o.contacts) {
    ASSERT_TRUE(c.peak_force && c.part_moved);  // the simulated cell measures both, always
    EXPECT_GE(*c.peak_force, 0);
    if (c.finger == 1 && c.part == 1 && c.phase == core::PickPhase::kApproach) landed = &c;
  }
  ASSERT_NE(landed, nullptr);
  // the finger came down on the neighbour's plate and pressed on it (the finger's own weight
  // is a few newtons; the weld drives it on)
  EXPECT_GT(*landed->peak_force, 5.0);
  EXPECT_EQ(o.held_part, -1);
  if (o.result == core::PickResult::kDropped) {
    EXPECT_TRUE(o.lost_phase);
  } else {
    EXPECT_FALSE(o.lost_phase);
  }
}

// The arm's limits on a finger landing on a neighbour's plate (8 mm thick, on the floor; the
// fingertips are meant to stop 1 mm above the floor). Without them the palm follows its path
// through whatever it meets; with the force limit the hand stalls on the plate, about 7 mm
// short of the grasp; with only a collision stop the pick is abandoned on the approach.
TEST(SimulatedCell, TheArmsForceLimitStallsTheHandOnABlockedNeighbour) {
  const std::vector<Pose> pile = {FlatBracket(0.01, -0.02), FlatBracket(0.01, 0.012)};
  auto pick = [&](double force_limit, double stop_force) {
    CellConfig config = BracketCell(2);
    config.physics.arm_force_limit = force_limit;
    config.physics.stop_force = stop_force;
    auto cell = Make(config);
    EXPECT_TRUE(cell->SetPile(pile, 7, true).ok());
    auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, -0.02, 0));
    EXPECT_TRUE(out.ok()) << out.error();
    return std::move(out).value();
  };
  const core::PickOutcome free_arm = pick(0, 0);
  ASSERT_TRUE(free_arm.approach_shortfall && free_arm.peak_hand_force);
  EXPECT_EQ(*free_arm.approach_shortfall, 0.0);  // it got to the grasp, through the neighbour
  EXPECT_FALSE(free_arm.stop_phase);
  EXPECT_NE(free_arm.result, core::PickResult::kBlocked);

  const core::PickOutcome limited = pick(15, 0);
  ASSERT_TRUE(limited.approach_shortfall && limited.peak_hand_force);
  EXPECT_GT(*limited.approach_shortfall, 0.004);
  EXPECT_LT(*limited.approach_shortfall, 0.012);
  EXPECT_GT(*limited.peak_hand_force, 15.0);  // it stalled because it met the limit
  EXPECT_LT(*limited.peak_hand_force, *free_arm.peak_hand_force);
  EXPECT_FALSE(limited.stop_phase);

  const core::PickOutcome stopped = pick(0, 20);
  EXPECT_EQ(stopped.result, core::PickResult::kBlocked);
  EXPECT_FALSE(stopped.success);
  ASSERT_TRUE(stopped.stop_phase);
  EXPECT_EQ(*stopped.stop_phase, core::PickPhase::kApproach);
  ASSERT_TRUE(stopped.peak_hand_force);
  EXPECT_GT(*stopped.peak_hand_force, 20.0);
  EXPECT_FALSE(stopped.slip);  // an abandoned pick judges no hold
}

// A grasp with nothing in the way meets only the target's weight and its own squeeze, which
// cancels but for the moment one finger reaches the part before the other (at most one
// finger's force): the approach never stalls and the stop never trips.
TEST(SimulatedCell, AGraspWithNothingInTheWayStaysFarBelowTheArmsLimits) {
  const CellConfig config = BracketCell(1);
  auto cell = Make(config);
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, 0.0)}, 7, true).ok());
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, 0.0, 0));
  ASSERT_TRUE(out.ok()) << out.error();
  const core::PickOutcome& o = out.value();
  EXPECT_TRUE(o.success);
  ASSERT_TRUE(o.peak_hand_force && o.approach_shortfall);
  EXPECT_LT(*o.peak_hand_force, config.physics.finger_force_limit + config.part.Mass() * 9.81);
  EXPECT_GT(*o.peak_hand_force, 0.5 * config.part.Mass() * 9.81);  // it carried the part
  EXPECT_EQ(*o.approach_shortfall, 0.0);
}

// The fingers close at the gripper's speed, not in a slam: the opening shrinks at most at
// 2 × finger_speed until they meet the plate, and the hand's peak force stays below one
// finger's force limit plus the part's weight (a 2 m/s slam gave impact transients of 40 N).
TEST(SimulatedCell, TheFingersCloseAtTheGrippersSpeedNotInASlam) {
  const CellConfig config = BracketCell(1);
  auto cell = Make(config);
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, 0.0)}, 7, true).ok());
  std::vector<PickFrame> frames;
  cell->SetFrameObserver([&](const PickFrame& f) { frames.push_back(f); }, 10);
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, 0.0, 0));
  cell->SetFrameObserver({}, 1);
  ASSERT_TRUE(out.ok()) << out.error();
  ASSERT_TRUE(out.value().success);
  const double v = config.physics.finger_speed;
  double fastest = 0, closing_time = 0;
  for (size_t k = 1; k < frames.size(); ++k) {
    if (frames[k].phase != core::PickPhase::kClosing) continue;
    const double rate =
        (frames[k - 1].opening - frames[k].opening) / (frames[k].time - frames[k - 1].time);
    fastest = std::max(fastest, rate);
    if (frames[k].opening > 0.031) closing_time = frames[k].time;
  }
  // from the 60 mm preshape to the 30 mm plate: 15 mm a finger at 50 mm/s, about 0.3 s
  EXPECT_LE(fastest, 2 * v * 1.05);
  EXPECT_GT(fastest, 2 * v * 0.8);
  const double closing_start = cell->gripper().approach_distance / config.motion.approach_speed;
  EXPECT_NEAR(closing_time - closing_start, 0.015 / v, 0.05);
  ASSERT_TRUE(out.value().peak_hand_force);
  EXPECT_LT(*out.value().peak_hand_force,
            config.physics.finger_force_limit + config.part.Mass() * 9.81);
  EXPECT_NEAR(out.value().final_opening, 0.030, 0.002);
  // a finger speed must be positive
  CellConfig bad = config;
  bad.physics.finger_speed = 0;
  EXPECT_THROW((void)SimulatedCell::Create(bad), std::invalid_argument);
}

TEST(SimulatedCell, NegativeArmLimitsAreRefused) {
  CellConfig config = BracketCell(1);
  config.physics.arm_force_limit = -1;
  EXPECT_THROW((void)SimulatedCell::Create(config), std::invalid_argument);
  config.physics.arm_force_limit = 15;
  config.physics.stop_force = std::nan("");
  EXPECT_THROW((void)SimulatedCell::Create(config), std::invalid_argument);
  config.physics.stop_force = 50;
  config.physics.stop_filter_time = 0;
  EXPECT_THROW((void)SimulatedCell::Create(config), std::invalid_argument);
}

TEST(SimulatedCell, ACleanGraspNeitherPushesNorLosesItsTarget) {
  auto cell = Make(BracketCell(1));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, 0.0)}, 7, true).ok());
  const auto out = cell->Execute(AcrossPlate(cell->gripper(), 0.02, 0.0, 0));
  ASSERT_TRUE(out.ok()) << out.error();
  ASSERT_TRUE(out.value().success);
  ASSERT_TRUE(out.value().target_push);
  EXPECT_LT(*out.value().target_push, 0.001);
  EXPECT_FALSE(out.value().lost_phase);
  EXPECT_FALSE(out.value().lost_slip);
}

TEST(SimulatedCell, WatchingAPickFrameByFrameDoesNotChangeIt) {
  auto cell = Make(BracketCell(2));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.01, -0.02), FlatBracket(0.01, 0.012)}, 7, true).ok());
  const core::PickRequest r = AcrossPlate(cell->gripper(), 0.02, -0.02, 0);
  const auto unwatched = cell->Execute(r);
  ASSERT_TRUE(unwatched.ok());
  cell->RestorePile();
  std::vector<PickFrame> frames;
  cell->SetFrameObserver([&](const PickFrame& f) { frames.push_back(f); }, 50);
  const auto watched = cell->Execute(r);
  cell->SetFrameObserver({}, 1);
  ASSERT_TRUE(watched.ok());
  EXPECT_EQ(watched.value().result, unwatched.value().result);
  ASSERT_EQ(watched.value().contacts.size(), unwatched.value().contacts.size());
  for (size_t k = 0; k < watched.value().contacts.size(); ++k) {
    EXPECT_EQ(watched.value().contacts[k].time, unwatched.value().contacts[k].time);
    EXPECT_EQ(watched.value().contacts[k].peak_force, unwatched.value().contacts[k].peak_force);
  }
  // a frame every 50 steps of the pick and one at its end; times increase; every contact shows
  // up once as new
  const double dt = cell->config().physics.timestep;
  ASSERT_GT(frames.size(), 10u);
  EXPECT_NEAR(frames.front().time, 50 * dt, 1e-9);
  EXPECT_NEAR(frames.back().time, watched.value().duration, 1e-9);
  size_t new_contacts = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    if (k > 0) {
      EXPECT_GE(frames[k].time, frames[k - 1].time);
    }
    EXPECT_EQ(frames[k].X_WO.size(), 2u);
    new_contacts += frames[k].new_contacts.size();
  }
  EXPECT_EQ(new_contacts, watched.value().contacts.size());
  EXPECT_EQ(frames.front().phase, core::PickPhase::kApproach);
  EXPECT_THROW(cell->SetFrameObserver({}, 0), std::invalid_argument);
}

TEST(SimulatedCell, TheCellsDescriptionChangesWithWhatExecutesAPick) {
  const CellConfig a = BracketCell(2);
  CellConfig b = a;
  EXPECT_EQ(CellDescription(a), CellDescription(b));
  b.physics.finger_force_limit *= 1.5;
  EXPECT_NE(CellDescription(a), CellDescription(b));
  b = a;
  b.motion.lift_height += 0.01;
  EXPECT_NE(CellDescription(a), CellDescription(b));
  b = a;
  b.gripper.approach_distance += 0.001;
  EXPECT_NE(CellDescription(a), CellDescription(b));
}

TEST(SimulatedCell, RestorePileUndoesAPick) {
  auto cell = Make(BracketCell(1));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.0, 0.0)}, 3, true).ok());
  const Pose settled = cell->PartPoses()[0];
  ASSERT_TRUE(cell->Execute(AcrossPlate(cell->gripper(), 0.01, 0.0, 0)).ok());
  EXPECT_GT((cell->PartPoses()[0].translation() - settled.translation()).norm(), 0.1);
  cell->RestorePile();
  EXPECT_EQ(cell->PartPoses()[0].matrix(), settled.matrix());
}

TEST(SimulatedCell, BadRequestsAreRefused) {
  auto cell = Make(BracketCell(1));
  ASSERT_TRUE(cell->SetPile({FlatBracket(0.0, 0.0)}, 3, true).ok());
  core::PickRequest r = AcrossPlate(cell->gripper(), 0.0, 0.0, 5);
  EXPECT_THROW((void)cell->Execute(r), std::invalid_argument);
  r.target = 0;
  r.grasp.preshape_opening = 1.0;
  EXPECT_THROW((void)cell->Execute(r), std::invalid_argument);
  CellConfig bad = BracketCell(0);
  EXPECT_THROW((void)SimulatedCell::Create(bad), std::invalid_argument);
}

TEST(SimulatedCell, WrittenSceneLoadsInMuJoCo) {
  const testing::TestDir dir("sim_scene_mjcf");
  auto cell = Make(BracketCell(9));
  ASSERT_TRUE(cell->NewPile(5).ok());
  const std::string xml = cell->SceneMjcf("l_bracket.stl");
  { std::ofstream(dir.path() / "scene.xml") << xml; }
  ASSERT_TRUE(storage::WriteMeshStl(dir.path() / "l_bracket.stl", cell->config().part.mesh).ok());
  char error[1000] = "";
  mjModel* m = mj_loadXML((dir.path() / "scene.xml").c_str(), nullptr, error, sizeof error);
  ASSERT_NE(m, nullptr) << error;
  EXPECT_EQ(m->nmesh, 1);
  EXPECT_EQ(m->nmocap, 1);
  // nine free parts and the palm: 10 free joints, plus two finger slides
  EXPECT_EQ(m->njnt, 12);
  // the part's mass is the pieces' (the visual mesh has no mass)
  const int body = mj_name2id(m, mjOBJ_BODY, "part3");
  EXPECT_NEAR(m->body_mass[body], cell->config().part.Mass(), 1e-9);
  // the parts start where the cell has them
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  const Vector3d p(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]);
  EXPECT_LT((p - cell->PartPoses()[3].translation()).norm(), 1e-8);
  mj_deleteData(d);
  mj_deleteModel(m);
}

}  // namespace
}  // namespace binpick::sim
