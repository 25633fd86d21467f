#pragma once
/// @file
/// The cell's outcome sensor: how a cell that cannot see the truth labels a pick from what it
/// can sense. A real cell reads its gripper's finger opening after the lift and, where it has
/// one, a weight at the end of the transfer; the simulated cell reports the exact physical
/// values and SenseOutcome adds each sensor's noise and applies its threshold, so simulated
/// labels are wrong where a real cell's would be (docs/robot-cell.md#the-outcome-sensor).
/// Pure functions of their inputs and the caller's seed.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/enum_names.h"
#include "core/gripper_model.h"
#include "core/part_model.h"

namespace binpick::core {

/// Which sensors label a pick.
enum class OutcomeSensor {
  kTruth,        ///< the simulator's ground truth (no real cell has it)
  kWidth,        ///< the fingers' opening after the lift
  kWidthWeight,  ///< the opening after the lift and the weight at the end of the transfer
};
inline constexpr EnumNames<OutcomeSensor, 3> kOutcomeSensorNames{
    {{{OutcomeSensor::kTruth, "truth"},
      {OutcomeSensor::kWidth, "width"},
      {OutcomeSensor::kWidthWeight, "width+weight"}}}};
/// The sensor simulated collection labels with unless told otherwise: the finger-opening check
/// every electric parallel gripper offers.
inline constexpr OutcomeSensor kDefaultOutcomeSensor = OutcomeSensor::kWidth;

/// What the sensors read (or, from the simulator before noise, what is physically there).
struct SensorReadings {
  /// The fingers' inner-face distance at the end of the lift [m]; empty when the pick never
  /// got there (the arm's collision stop) or the cell has no such reading.
  std::optional<double> opening_after_lift;
  /// The mass in the hand at the end of the transfer [kg], as a wrist force sensor or a scale
  /// at the place station reads it; empty when the pick never got there or no such sensor.
  std::optional<double> held_mass;
};

/// The sensors' noise and thresholds. Constant for a cell and part.
struct OutcomeSensorModel {
  /// The opening reading's standard deviation [m]: a jaw encoder's count (0.4 mm on a
  /// Robotiq-class gripper) and the finger pads' give under the grip force.
  double opening_noise = 0.0005;
  /// A part is taken to be held when the opening reads more than this [m].
  double opening_threshold = 0.004;
  /// The weight reading's standard deviation [kg]: 0.05 N, a wrist force sensor at rest.
  double mass_noise = 0.005;
  /// A part is taken to be in the hand when the weight reads more than this [kg].
  double mass_threshold = 0.03;

  /// The model for a part: the opening threshold at half the part's thinnest piece dimension
  /// (a grip narrower than that reads as fingers closed on nothing), the mass threshold at
  /// half the part's mass. The gripper's closed opening is added to the opening threshold.
  static OutcomeSensorModel For(const GripperModel& gripper, const PartModel& part);
};

/// A sensed pick.
struct SensedOutcome {
  bool success = false;
  OutcomeSensor sensor = OutcomeSensor::kTruth;
  SensorReadings readings;  ///< with the sensors' noise (empty fields where not read)
  /// How far the deciding reading lay from its threshold, in the sensor's standard deviations,
  /// positive on the success side: the opening's for `width`; the smaller of the two for
  /// `width+weight` (its sign is the verdict). Empty for `truth` and for a pick the cell
  /// stopped (the verdict is then certain).
  std::optional<double> margin;
};

/// Labels a pick as `sensor` would. `exact`: the physical values (the simulator's); `stopped`:
/// the arm's collision stop ended the pick (a controller event every cell knows: failure);
/// `true_success` is used only by kTruth. The noise is drawn from `seed`.
SensedOutcome SenseOutcome(OutcomeSensor sensor, const SensorReadings& exact, bool stopped,
                           bool true_success, const OutcomeSensorModel& model, uint64_t seed);

/// The verdict and margin of readings a cell has already taken (a real cell's, or a stored
/// trial's), without adding noise. Empty when the readings `sensor` needs are missing.
std::optional<SensedOutcome> JudgeReadings(OutcomeSensor sensor, const SensorReadings& readings,
                                           const OutcomeSensorModel& model);

/// The probability that a label of `success` is wrong given the sensor's margin: the chance
/// that noise of the sensor's deviation moved a reading across its threshold, Φ(−m) for a label
/// on the reading's side (m the margin towards the label), 1 − Φ(−m) against it. 0 without a
/// margin.
double SensorDoubt(const std::optional<double>& margin, bool label_success);

}  // namespace binpick::core
