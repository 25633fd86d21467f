// The first-cause rule of docs/failures.md on hand-made facts, one case for each branch.
#include "core/pick_analysis.h"

#include <numbers>

#include <gtest/gtest.h>

namespace {

using binpick::core::FingerContact;
using binpick::core::NameFirstCause;
using binpick::core::PickCause;
using binpick::core::PickFacts;
using binpick::core::PickPhase;
using binpick::core::PickResult;
using binpick::core::PoseError;

constexpr double kDeg = std::numbers::pi / 180;

PickFacts Failed(PickResult r) {
  PickFacts f;
  f.result = r;
  f.pose_error = PoseError{0.001, 1 * kDeg};
  f.target_push = 0.0005;
  return f;
}

FingerContact Contact(int finger, int part, PickPhase phase, double time, double force,
                      double moved) {
  return {finger, part, phase, time, force, moved};
}

TEST(PickAnalysis, ASuccessHasNoCauseAndNoResultIsUnknown) {
  PickFacts f = Failed(PickResult::kSuccess);
  f.pose_error = PoseError{0.02, 0};  // even far off: it worked
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kNone);
  EXPECT_EQ(NameFirstCause(PickFacts{}).cause, PickCause::kUnknown);
}

TEST(PickAnalysis, APoseOffComesFirstAndSaysByHowMuch) {
  PickFacts f = Failed(PickResult::kMissed);
  f.pose_error = PoseError{0.0072, 3.1 * kDeg};
  f.target_push = 0.01;  // also pushed: the pose comes first
  const auto c = NameFirstCause(f);
  EXPECT_EQ(c.cause, PickCause::kPoseOff);
  EXPECT_EQ(c.text, "pose 7.2 mm / 3.1° off");
  f.pose_error = PoseError{0.001, 6 * kDeg};  // the turn alone
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kPoseOff);
  f.pose_error = PoseError{0.005, 5 * kDeg};  // on the limits: right
  EXPECT_NE(NameFirstCause(f).cause, PickCause::kPoseOff);
}

TEST(PickAnalysis, ACollisionStopComesAfterThePoseAndNamesTheHardestContactOfItsPhase) {
  PickFacts f = Failed(PickResult::kBlocked);
  f.stop_phase = PickPhase::kApproach;
  f.peak_hand_force = 52.4;
  f.target_push = 0.006;  // also pushed: the stop comes first
  f.contacts = {Contact(-1, 2, PickPhase::kApproach, 0.10, 8.0, 0),
                Contact(1, 4, PickPhase::kApproach, 0.20, 47.5, 0.001),
                Contact(1, 5, PickPhase::kClosing, 0.05, 90, 0)};
  const auto c = NameFirstCause(f);
  EXPECT_EQ(c.cause, PickCause::kBlocked);
  EXPECT_EQ(c.text,
            "the arm stopped on 52.4 N during approach, finger +y pressing on part 4 (47.5 N)");
  f.pose_error = PoseError{0.009, 0};  // a wrong pose comes before the stop
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kPoseOff);
  // a cell that reports neither force nor phase still says the arm stopped
  PickFacts bare = Failed(PickResult::kBlocked);
  EXPECT_EQ(NameFirstCause(bare).text, "the arm stopped");
}

TEST(PickAnalysis, ANeighbourTouchedOnApproachWithTheTargetMovedNamesTheFirstTouch) {
  PickFacts f = Failed(PickResult::kDropped);
  f.target_push = 0.006;
  f.contacts = {Contact(-1, 2, PickPhase::kApproach, 0.30, 1, 0),
                Contact(1, 4, PickPhase::kApproach, 0.12, 3, 0.001),
                Contact(1, 5, PickPhase::kClosing, 0.05, 9, 0)};
  const auto c = NameFirstCause(f);
  EXPECT_EQ(c.cause, PickCause::kPushedOnApproach);
  EXPECT_EQ(c.text,
            "finger +y landed on part 4 during approach and the target moved 6.0 mm before "
            "closing");
  f.contacts.clear();
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kTargetPushed);
  EXPECT_EQ(NameFirstCause(f).text, "the fingers pushed the target 6.0 mm during approach");
}

TEST(PickAnalysis, ANeighbourPressedOrMovedOnApproachCountsOnlyAboveItsThresholds) {
  PickFacts f = Failed(PickResult::kMissed);
  f.contacts = {Contact(0, -1, PickPhase::kApproach, 0.2, 4.9, 0.0049)};
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kNoHold);  // a light touch
  f.contacts = {Contact(0, -1, PickPhase::kApproach, 0.2, 12.5, 0.0)};
  const auto c = NameFirstCause(f);
  EXPECT_EQ(c.cause, PickCause::kNeighbourOnApproach);
  EXPECT_EQ(c.text, "the palm landed on an unestimated neighbour during approach (12.5 N)");
  f.contacts = {Contact(-1, 3, PickPhase::kApproach, 0.2, 1.0, 0.008)};
  EXPECT_EQ(NameFirstCause(f).cause, PickCause::kNeighbourOnApproach);
  EXPECT_EQ(NameFirstCause(f).text,
            "finger -y landed on part 3 during approach (1.0 N, moved it 8.0 mm)");
}

TEST(PickAnalysis, ResultKindsNameTheirOwnCauses) {
  PickFacts dropped = Failed(PickResult::kDropped);
  dropped.lost_phase = PickPhase::kTransfer;
  dropped.lost_slip = 0.009;
  EXPECT_EQ(NameFirstCause(dropped).cause, PickCause::kSlipped);
  EXPECT_EQ(NameFirstCause(dropped).text, "dropped during transfer after slipping 9.0 mm");

  PickFacts wrong = Failed(PickResult::kWrongPart);
  wrong.held_part = 3;
  EXPECT_EQ(NameFirstCause(wrong).cause, PickCause::kOtherPart);
  EXPECT_EQ(NameFirstCause(wrong).text, "part 3 ended in the hand instead of the target");

  EXPECT_EQ(NameFirstCause(Failed(PickResult::kStillInBox)).cause, PickCause::kStillInBox);

  PickFacts missed = Failed(PickResult::kMissed);
  missed.contacts = {Contact(-1, 1, PickPhase::kClosing, 0.5, 8, 0)};
  EXPECT_EQ(NameFirstCause(missed).cause, PickCause::kNeighbourOnClosing);
  EXPECT_EQ(NameFirstCause(missed).text,
            "finger -y closed on part 1 (8.0 N) and the target was not held");
  missed.contacts.clear();
  EXPECT_EQ(NameFirstCause(missed).cause, PickCause::kNoHold);
}

TEST(PickAnalysis, CauseNamesRoundTrip) {
  for (PickCause c : binpick::core::AllPickCauses()) {
    EXPECT_EQ(binpick::core::ParsePickCause(binpick::core::PickCauseName(c)), c);
  }
  EXPECT_FALSE(binpick::core::ParsePickCause("pushed"));
  for (PickResult r : binpick::core::AllPickResults()) {
    EXPECT_EQ(binpick::core::ParsePickResult(binpick::core::PickResultName(r)), r);
  }
  EXPECT_EQ(binpick::core::AllPickResults().size(), 6u);
  EXPECT_EQ(binpick::core::PickResultName(PickResult::kBlocked), "blocked");
}

TEST(PickAnalysis, PoseErrorOfATurnAndShiftAndModuloASymmetryAxis) {
  binpick::core::Pose a = binpick::core::Pose::Identity();
  binpick::core::Pose b = a;
  b.translation() = Eigen::Vector3d(0.003, 0.004, 0);
  b.linear() = Eigen::AngleAxisd(10 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const PoseError e = binpick::core::ComparePoses(b, a, {});
  EXPECT_NEAR(e.translation, 0.005, 1e-12);
  EXPECT_NEAR(e.rotation, 10 * kDeg, 1e-12);
  EXPECT_FALSE(e.Within(0.005, 5 * kDeg));
  EXPECT_TRUE(e.Within(0.005, 10.001 * kDeg));
  // a turn about the part's own axis of revolution is no error at all
  binpick::core::PartSymmetry about_x;
  about_x.axis_O = Eigen::Vector3d::UnitX();
  EXPECT_NEAR(binpick::core::ComparePoses(b, a, about_x).rotation, 0, 1e-9);
}

}  // namespace
