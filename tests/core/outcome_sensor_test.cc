// The outcome sensor on analytic picks: what each sensor reads, where it is right and where a
// real cell's label would be wrong.
#include "core/outcome_sensor.h"

#include <cmath>

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

// a bracket-like part: 8 mm thinnest, 60 g
PartModel Bracket() {
  PartModel p;
  p.name = "test_bracket";
  PartPiece base;
  base.size = Eigen::Vector3d(0.06, 0.03, 0.008);
  p.pieces = {base};
  p.density = 0.06 / (0.06 * 0.03 * 0.008);  // 60 g
  return p;
}

OutcomeSensorModel Model() { return OutcomeSensorModel::For(GripperModel{}, Bracket()); }

TEST(OutcomeSensorTest, ThresholdsFollowThePartAndTheGripper) {
  const OutcomeSensorModel m = Model();
  EXPECT_NEAR(m.opening_threshold, 0.004, 1e-12);  // half of 8 mm, fingers closed at 0
  EXPECT_NEAR(m.mass_threshold, 0.03, 1e-9);
  GripperModel g;
  g.closed_half_opening = 0.001;  // fingers that stop 2 mm apart
  EXPECT_NEAR(OutcomeSensorModel::For(g, Bracket()).opening_threshold, 0.006, 1e-12);
  PartModel shaft;
  shaft.name = "shaft";
  PartPiece rod;
  rod.shape = PartPiece::Shape::kCylinder;
  rod.size = Eigen::Vector3d(0.009, 0.009, 0.07);  // 18 mm across
  shaft.pieces = {rod};
  EXPECT_NEAR(OutcomeSensorModel::For(GripperModel{}, shaft).opening_threshold, 0.009, 1e-12);
  EXPECT_THROW(OutcomeSensorModel::For(GripperModel{}, PartModel{}), std::invalid_argument);
}

TEST(OutcomeSensorTest, AnEdgeGripThatDropsAfterTheCheckReadsAsSuccessByWidthAlone) {
  // held by an edge 6 mm wide through the lift, lost in the transfer: nothing weighed at its end
  const SensorReadings exact{0.006, 0.0};
  const auto width = SenseOutcome(OutcomeSensor::kWidth, exact, false, false, Model(), 7);
  EXPECT_TRUE(width.success);  // the label is wrong
  ASSERT_TRUE(width.margin);
  EXPECT_GT(*width.margin, 2);  // 2 mm over the threshold at 0.5 mm noise: about 4 sd
  const auto weight = SenseOutcome(OutcomeSensor::kWidthWeight, exact, false, false, Model(), 7);
  EXPECT_FALSE(weight.success);  // the weight at the place station catches it
  EXPECT_LT(*weight.margin, -4);
}

TEST(OutcomeSensorTest, ANeighbourCarriedInsteadOfTheTargetReadsAsSuccessByEither) {
  const SensorReadings exact{0.008, 0.06};  // another bracket, held across its 8 mm
  for (const OutcomeSensor s : {OutcomeSensor::kWidth, OutcomeSensor::kWidthWeight})
    EXPECT_TRUE(SenseOutcome(s, exact, false, false, Model(), 3).success);
  // truth is the only one that knows
  EXPECT_FALSE(SenseOutcome(OutcomeSensor::kTruth, exact, false, false, Model(), 3).success);
}

TEST(OutcomeSensorTest, ACleanSuccessAndAMissReadAsTheyAre) {
  const auto clean =
      SenseOutcome(OutcomeSensor::kWidthWeight, {0.030, 0.06}, false, true, Model(), 11);
  EXPECT_TRUE(clean.success);
  EXPECT_GT(*clean.margin, 5);  // the weight's (30 g over at 5 g noise) is the smaller
  ASSERT_TRUE(clean.readings.opening_after_lift && clean.readings.held_mass);
  EXPECT_NEAR(*clean.readings.opening_after_lift, 0.030, 0.003);
  EXPECT_NEAR(*clean.readings.held_mass, 0.06, 0.03);
  const auto miss = SenseOutcome(OutcomeSensor::kWidth, {0.0, 0.0}, false, false, Model(), 11);
  EXPECT_FALSE(miss.success);
  EXPECT_LT(*miss.margin, 0);
  EXPECT_FALSE(miss.readings.held_mass);  // the width sensor weighs nothing
}

TEST(OutcomeSensorTest, AThinGripBelowTheThresholdReadsAsAMiss) {
  // a corner caught 3 mm wide, carried out: a success the width check calls a miss
  const auto r = SenseOutcome(OutcomeSensor::kWidth, {0.003, 0.06}, false, true, Model(), 5);
  EXPECT_FALSE(r.success);
}

TEST(OutcomeSensorTest, AStoppedPickIsAFailureWithoutAMargin) {
  const auto r = SenseOutcome(OutcomeSensor::kWidth, {}, true, false, Model(), 1);
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.margin);
  EXPECT_FALSE(r.readings.opening_after_lift);
}

TEST(OutcomeSensorTest, TheNoiseIsTheSeedsAndHasTheModelsDeviation) {
  const SensorReadings exact{0.02, 0.06};
  const auto a = SenseOutcome(OutcomeSensor::kWidthWeight, exact, false, true, Model(), 42);
  const auto b = SenseOutcome(OutcomeSensor::kWidthWeight, exact, false, true, Model(), 42);
  EXPECT_EQ(*a.readings.opening_after_lift, *b.readings.opening_after_lift);
  EXPECT_EQ(*a.readings.held_mass, *b.readings.held_mass);
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int seed = 0; seed < n; ++seed) {
    const double d = *SenseOutcome(OutcomeSensor::kWidth, exact, false, true, Model(), seed)
                          .readings.opening_after_lift -
                     0.02;
    sum += d;
    sum2 += d * d;
  }
  EXPECT_NEAR(sum / n, 0, 0.00005);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.0005, 0.00003);
}

TEST(OutcomeSensorTest, StoredReadingsAreJudgedWithoutNoise) {
  const auto j = JudgeReadings(OutcomeSensor::kWidth, {0.005, std::nullopt}, Model());
  ASSERT_TRUE(j);
  EXPECT_TRUE(j->success);
  EXPECT_NEAR(*j->margin, 2.0, 1e-9);  // 1 mm over at 0.5 mm
  EXPECT_FALSE(JudgeReadings(OutcomeSensor::kWidthWeight, {0.005, std::nullopt}, Model()));
  EXPECT_FALSE(JudgeReadings(OutcomeSensor::kWidth, {}, Model()));
  EXPECT_FALSE(JudgeReadings(OutcomeSensor::kTruth, {0.005, 0.06}, Model()));
}

TEST(OutcomeSensorTest, DoubtIsTheChanceNoiseCrossedTheThreshold) {
  EXPECT_DOUBLE_EQ(SensorDoubt(std::nullopt, true), 0);
  EXPECT_NEAR(SensorDoubt(0.0, true), 0.5, 1e-12);
  EXPECT_NEAR(SensorDoubt(3.0, true), 0.0013499, 1e-6);   // Φ(−3)
  EXPECT_NEAR(SensorDoubt(3.0, false), 0.9986501, 1e-6);  // a label against the reading
  EXPECT_NEAR(SensorDoubt(-1.0, false), 0.1586553, 1e-6);
}

}  // namespace
}  // namespace binpick::core
