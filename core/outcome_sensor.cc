#include "core/outcome_sensor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/random.h"

namespace binpick::core {

OutcomeSensorModel OutcomeSensorModel::For(const GripperModel& gripper, const PartModel& part) {
  double thinnest = std::numeric_limits<double>::infinity();
  for (const PartPiece& p : part.pieces) {
    const double d = p.shape == PartPiece::Shape::kBox
                         ? p.size.minCoeff()
                         : std::min(2 * p.size.x(), p.size.z());  // (radius, radius, length)
    thinnest = std::min(thinnest, d);
  }
  BINPICK_THROW_UNLESS(std::isfinite(thinnest) && thinnest > 0,
                       "OutcomeSensorModel::For: part " << part.name << " has no pieces");
  OutcomeSensorModel m;
  const std::array<double, 2> closed{gripper.min_joint_angle, gripper.min_joint_angle};
  m.opening_threshold = gripper.OpeningFromJointAngles(closed) + thinnest / 2;
  m.mass_threshold = part.Mass() / 2;
  return m;
}

namespace {

// the margin of one reading against its threshold, in standard deviations
double Margin(double reading, double threshold, double noise) {
  return (reading - threshold) / noise;
}

}  // namespace

std::optional<SensedOutcome> JudgeReadings(OutcomeSensor sensor, const SensorReadings& readings,
                                           const OutcomeSensorModel& model) {
  if (sensor == OutcomeSensor::kTruth || !readings.opening_after_lift) return std::nullopt;
  SensedOutcome out;
  out.sensor = sensor;
  out.readings.opening_after_lift = readings.opening_after_lift;
  double margin =
      Margin(*readings.opening_after_lift, model.opening_threshold, model.opening_noise);
  if (sensor == OutcomeSensor::kWidthWeight) {
    // a pick that ended before the transfer's end has nothing to weigh: a failure for sure
    if (!readings.held_mass) return std::nullopt;
    out.readings.held_mass = readings.held_mass;
    margin = std::min(margin, Margin(*readings.held_mass, model.mass_threshold, model.mass_noise));
  }
  out.margin = margin;
  out.success = margin > 0;
  return out;
}

SensedOutcome SenseOutcome(OutcomeSensor sensor, const SensorReadings& exact, bool stopped,
                           bool true_success, const OutcomeSensorModel& model, uint64_t seed) {
  SensedOutcome out;
  out.sensor = sensor;
  if (sensor == OutcomeSensor::kTruth) {
    out.success = true_success;
    return out;
  }
  if (stopped) return out;  // the controller's stop: a failure every cell knows
  // missing exact values where the pick ran to its end would be a cell's bug
  BINPICK_DEMAND(exact.opening_after_lift.has_value());
  Rng rng(SplitMix64(seed));
  SensorReadings read;
  read.opening_after_lift =
      std::max(0.0, *exact.opening_after_lift + model.opening_noise * StandardNormal(rng));
  if (sensor == OutcomeSensor::kWidthWeight) {
    BINPICK_DEMAND(exact.held_mass.has_value());
    read.held_mass = *exact.held_mass + model.mass_noise * StandardNormal(rng);
  }
  return *JudgeReadings(sensor, read, model);
}

double SensorDoubt(const std::optional<double>& margin, bool label_success) {
  if (!margin) return 0;
  const double towards_label = label_success ? *margin : -*margin;
  return 0.5 * std::erfc(towards_label / std::sqrt(2.0));  // Φ(−m)
}

}  // namespace binpick::core
