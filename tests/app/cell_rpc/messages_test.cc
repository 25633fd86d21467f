// The cell protocol's messages: every core value survives the trip, and every message a
// careless or hostile other end could send is refused with a line naming what is wrong.
#include "app/cell_rpc/messages.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace binpick::cell_rpc {
namespace {

core::Pose SomePose() {
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  return X;
}

Capture SmallCapture() {
  Capture c;
  c.image.camera = {4, 3, 10, 10, 1.5, 1};
  c.image.X_WC = SomePose();
  c.image.depth = {0, 1, 2, 3, 600, 601, 602, 603, 65535, 0, 7, 8};
  c.truth = core::CaptureTruth{{SomePose(), core::Pose::Identity()},
                               {-1, 0, 1, 1, 0, 0, -3, -2, 1, 1, 0, 0}};
  return c;
}

TEST(CellMessages, PosesKeepTheirRotationMatrixBitForBit) {
  const core::Pose X = SomePose();
  pb::Pose p;
  ToProto(X, &p);
  const auto back = FromProto(p, "pose");
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back.value().matrix(), X.matrix());
  // a quaternion alone (what a hand-written driver sends) gives the same rotation to 1e-12
  p.clear_rotation();
  const auto q = FromProto(p, "pose");
  ASSERT_TRUE(q) << q.error();
  EXPECT_LT((q.value().matrix() - X.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CellMessages, BadPosesAreRefusedByName) {
  pb::Pose p;
  ToProto(SomePose(), &p);
  p.clear_rotation();
  p.set_qw(2);
  auto r = FromProto(p, "grasp_pose");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("grasp_pose: quaternion of norm"), std::string::npos) << r.error();
  ToProto(SomePose(), &p);
  p.set_rotation(0, 3);
  r = FromProto(p, "camera_pose");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("camera_pose: the rotation matrix is not a rotation"),
            std::string::npos);
  p.add_rotation(0);
  EXPECT_NE(FromProto(p, "x").error().find("10 values, not 9"), std::string::npos);
  p.clear_rotation();
  p.set_x(std::nan(""));
  EXPECT_NE(FromProto(p, "x").error().find("non-finite"), std::string::npos);
}

TEST(CellMessages, DescriptionsRoundTripAndOtherVersionsAreRefused) {
  core::CellInfo info;
  info.name = "hironx@lab";
  info.simulated = false;
  info.part = "flanged_shaft";
  info.part_mesh_sha256 = std::string(64, 'c');
  info.num_parts = 7;
  info.bin.inner_x = 0.3;
  info.gripper.preshape_opening = 0.065;
  info.camera.fx = 600;
  info.X_WC = SomePose();
  info.digest = "abc";
  pb::DescribeReply reply = ToProto(info);
  const auto back = FromProto(reply);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back.value().name, "hironx@lab");
  EXPECT_FALSE(back.value().simulated);
  EXPECT_EQ(back.value().part, "flanged_shaft");
  EXPECT_EQ(back.value().num_parts, 7);
  EXPECT_EQ(back.value().bin.inner_x, 0.3);
  EXPECT_EQ(back.value().gripper.preshape_opening, 0.065);
  EXPECT_EQ(back.value().camera.fx, 600);
  EXPECT_EQ(back.value().X_WC.matrix(), info.X_WC.matrix());
  EXPECT_EQ(back.value().digest, "abc");

  reply.set_protocol(kProtocolVersion + 1);
  EXPECT_EQ(FromProto(reply).error(), "the cell speaks protocol version 2, this binpick version 1");
  reply = ToProto(info);
  reply.mutable_bin()->set_wall_height(-1);
  EXPECT_NE(FromProto(reply).error().find("wall_height"), std::string::npos);
  reply = ToProto(info);
  reply.set_gripper_json("{not json");
  EXPECT_FALSE(FromProto(reply));
  reply = ToProto(info);
  reply.mutable_intrinsics()->set_width(100000);
  EXPECT_NE(FromProto(reply).error().find("must be 1 to 8192"), std::string::npos);
}

TEST(CellMessages, CapturesRoundTripRawAndAsPng) {
  for (bool png : {false, true}) {
    const Capture c = SmallCapture();
    const pb::CaptureReply reply = ToProto(c, png);
    EXPECT_EQ(reply.has_depth_png(), png);
    const auto back = FromProto(reply);
    ASSERT_TRUE(back) << back.error();
    EXPECT_EQ(back.value().image.depth, c.image.depth);
    EXPECT_EQ(back.value().image.camera.cx, 1.5);
    EXPECT_EQ(back.value().image.X_WC.matrix(), c.image.X_WC.matrix());
    ASSERT_TRUE(back.value().truth);
    EXPECT_EQ(back.value().truth->pixel_part, c.truth->pixel_part);
    ASSERT_EQ(back.value().truth->X_WO.size(), 2u);
  }
}

TEST(CellMessages, MalformedCapturesAreRefused) {
  pb::CaptureReply reply = ToProto(SmallCapture());
  reply.set_depth_u16(std::string(23, '\0'));
  EXPECT_EQ(FromProto(reply).error(), "depth_u16 holds 23 bytes, 4 x 3 px need 24");
  reply = ToProto(SmallCapture());
  reply.clear_depth_u16();
  EXPECT_NE(FromProto(reply).error().find("holds no depth"), std::string::npos);
  reply = ToProto(SmallCapture(), true);
  reply.mutable_intrinsics()->set_width(5);
  EXPECT_NE(FromProto(reply).error().find("depth_png is 4 x 3 px, the intrinsics say 5 x 3"),
            std::string::npos);
  reply = ToProto(SmallCapture());
  reply.set_depth_png("not a png");
  EXPECT_NE(FromProto(reply).error().find("depth_png: "), std::string::npos);
  reply = ToProto(SmallCapture());
  reply.set_depth_unit(0);
  EXPECT_NE(FromProto(reply).error().find("depth_unit 0"), std::string::npos);
  reply = ToProto(SmallCapture());
  reply.mutable_truth()->set_pixel_part(std::string(47, '\0'));
  EXPECT_NE(FromProto(reply).error().find("truth.pixel_part holds 47 bytes"), std::string::npos);
  reply = ToProto(SmallCapture());
  std::string ids = reply.truth().pixel_part();
  ids[0] = 9;  // part 9 of 2
  ids[1] = ids[2] = ids[3] = 0;
  reply.mutable_truth()->set_pixel_part(ids);
  EXPECT_NE(FromProto(reply).error().find("names part 9 of 2"), std::string::npos);
  reply = ToProto(SmallCapture());
  reply.set_color_rgb(std::string(5, 'x'));
  EXPECT_NE(FromProto(reply).error().find("color_rgb holds 5 bytes"), std::string::npos);
}

TEST(CellMessages, RequestsRoundTripAndBadOnesAreRefused) {
  core::PickRequest q{{SomePose(), 0.06, 0.02}, 4, {0.1, -0.2, 0.3, 0, 0, 1}};
  pb::ExecuteRequest m = ToProto(q, 0.05);
  EXPECT_EQ(m.approach_distance(), 0.05);
  auto back = FromProto(m);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back.value().grasp.X_WG.matrix(), q.grasp.X_WG.matrix());
  EXPECT_EQ(back.value().grasp.preshape_opening, 0.06);
  EXPECT_EQ(back.value().grasp.grasp_opening, 0.02);
  EXPECT_EQ(back.value().target, 4);
  EXPECT_EQ(back.value().joints, q.joints);

  m.set_grasp_opening(0.07);
  EXPECT_NE(FromProto(m).error().find("0 <= grasp <= preshape"), std::string::npos);
  m = ToProto(q, 0.05);
  m.set_target(-2);
  EXPECT_EQ(FromProto(m).error(), "target -2: must be >= -1");
  m = ToProto(q, -0.01);
  EXPECT_NE(FromProto(m).error().find("approach_distance -0.01"), std::string::npos);
  m = ToProto(q, 0.05);
  m.set_joints(1, std::numeric_limits<double>::infinity());
  EXPECT_NE(FromProto(m).error().find("non-finite angle"), std::string::npos);
}

TEST(CellMessages, OutcomesRoundTripAndContradictionsAreRefused) {
  core::PickOutcome o;
  o.success = false;
  o.result = core::PickResult::kBlocked;
  o.stop_phase = core::PickPhase::kApproach;
  o.contacts.push_back({-1, 3, core::PickPhase::kApproach, 0.25, 12.5, 0.004});
  o.contacts.push_back({0, -1, core::PickPhase::kClosing, 0.6, std::nullopt, std::nullopt});
  o.final_opening = 0.031;
  o.duration = 0.9;
  o.slip = 0.001;
  o.slip_G = Eigen::Vector3d(0.001, 0, 0);
  o.peak_hand_force = 55;
  o.approach_shortfall = 0.012;
  o.held_part = 2;
  pb::Outcome m = ToProto(o);
  auto back = FromProto(m);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back.value().result, core::PickResult::kBlocked);
  EXPECT_EQ(back.value().stop_phase, core::PickPhase::kApproach);
  ASSERT_EQ(back.value().contacts.size(), 2u);
  EXPECT_EQ(back.value().contacts[0].peak_force, 12.5);
  EXPECT_EQ(back.value().contacts[0].part_moved, 0.004);
  EXPECT_FALSE(back.value().contacts[1].peak_force);
  EXPECT_EQ(back.value().contacts[1].phase, core::PickPhase::kClosing);
  EXPECT_EQ(back.value().slip_G, o.slip_G);
  EXPECT_EQ(back.value().held_part, 2);
  EXPECT_FALSE(back.value().lost_phase);

  m.clear_stop_phase();
  EXPECT_NE(FromProto(m).error().find("exactly when the result is blocked"), std::string::npos);
  m = ToProto(o);
  m.set_success(true);
  EXPECT_NE(FromProto(m).error().find("contradicts result blocked"), std::string::npos);
  m = ToProto(o);
  m.set_result(static_cast<pb::Result>(42));
  EXPECT_NE(FromProto(m).error().find("result 42"), std::string::npos);
  m = ToProto(o);
  m.mutable_contacts(0)->set_finger(2);
  EXPECT_NE(FromProto(m).error().find("finger 2"), std::string::npos);
  m = ToProto(o);
  m.set_duration(std::nan(""));
  EXPECT_NE(FromProto(m).error().find("non-finite"), std::string::npos);
}

TEST(CellMessages, PileStatesSayWhenUnknown) {
  EXPECT_FALSE(FromProto(ToProto(std::nullopt)));
  const auto known = FromProto(ToProto(std::vector<bool>{true, false, true}));
  ASSERT_TRUE(known);
  EXPECT_EQ(*known, (std::vector<bool>{true, false, true}));
}

}  // namespace
}  // namespace binpick::cell_rpc
