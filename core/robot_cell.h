#pragma once
/// @file
/// The picking cell as the pipeline sees it: capture a depth frame, execute a grasp, report
/// what happened. The simulated MuJoCo cell (core/sim) is one implementation; a real cell (a
/// bridge to a robot controller and a sensor driver) is another. docs/robot-cell.md says what
/// an implementation must provide. World frame W: the cell's base frame, z up, metres.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/bin_clearing.h"
#include "core/bin_model.h"
#include "core/camera.h"
#include "core/enum_names.h"
#include "core/gripper_model.h"
#include "core/outcome_sensor.h"
#include "core/result.h"

namespace binpick::core {

/// The phases of one pick, in order. Contacts are reported with the phase they began in.
enum class PickPhase { kApproach, kClosing, kLift, kTransfer };
inline constexpr EnumNames<PickPhase, 4> kPickPhaseNames{{{{PickPhase::kApproach, "approach"},
                                                           {PickPhase::kClosing, "closing"},
                                                           {PickPhase::kLift, "lift"},
                                                           {PickPhase::kTransfer, "transfer"}}}};
std::string_view PickPhaseName(PickPhase p);  ///< "approach", "closing", "lift", "transfer"

/// A finger (or the palm) touching a part other than the target.
struct FingerContact {
  int finger = 1;  ///< +1 or −1 (core::Finger), 0 for the palm
  int part = 0;    ///< the cell's index of the touched part (ground truth in simulation;
                   ///< a real cell reports −1 when it cannot tell)
  PickPhase phase = PickPhase::kApproach;
  double time = 0;  ///< since the approach started [s]
  /// The largest normal force between this finger (or the palm) and the part over the phase
  /// [N]; empty when the cell cannot measure it.
  std::optional<double> peak_force;
  /// How far the touched part's centre of mass moved from the first touch to the end of the
  /// phase [m]; empty when the cell cannot tell.
  std::optional<double> part_moved;
};

/// Why a pick ended as it did.
enum class PickResult {
  kSuccess,     ///< the target was held and outside the box at the end
  kMissed,      ///< the fingers closed without holding the target
  kDropped,     ///< the target was held after closing but not at the end
  kStillInBox,  ///< held at the end but not out of the box
  kWrongPart,   ///< something other than the target ended in the hand
  kBlocked,     ///< the arm's collision stop tripped: the hand met more force than the arm
                ///< may push or pull with, and the pick was abandoned where it stood
};
/// The results' names, success first.
inline constexpr EnumNames<PickResult, 6> kPickResultNames{
    {{{PickResult::kSuccess, "success"},
      {PickResult::kMissed, "missed"},
      {PickResult::kDropped, "dropped"},
      {PickResult::kStillInBox, "still-in-box"},
      {PickResult::kWrongPart, "wrong-part"},
      {PickResult::kBlocked, "blocked"}}}};
std::string_view PickResultName(PickResult r);  ///< "success", "missed", "dropped", …
std::optional<PickResult> ParsePickResult(std::string_view s);
/// Every result kind, success first.
std::vector<PickResult> AllPickResults();
/// Their names for a message: "success, missed, …, wrong-part or blocked".
std::string PickResultList();
std::optional<PickPhase> ParsePickPhase(std::string_view s);

/// What the cell reports of one executed grasp.
struct PickOutcome {
  bool success = false;  ///< the paper's definition: grasped, lifted, placed out of the box
  PickResult result = PickResult::kMissed;
  std::vector<FingerContact> contacts;  ///< first touch of each (finger, part, phase)
  double final_opening = 0;             ///< inner-face distance of the fingers at the end [m]
  /// The target's displacement relative to the palm from the end of closing to the end of the
  /// pick [m]; present when the target was held throughout (simulation only).
  std::optional<double> slip;
  /// The same displacement as a vector in the wrist frame G [m].
  std::optional<Eigen::Vector3d> slip_G;
  /// The target's rotation relative to the palm over the same span [rad].
  std::optional<double> slip_angle;
  double duration = 0;  ///< of the whole pick, cell time [s]
  /// How far the target's centre of mass moved during the approach, before the fingers
  /// closed [m] (simulation only).
  std::optional<double> target_push;
  /// The phase at whose end the target was first found no longer held, for a target held
  /// after closing and lost later (a dropped pick).
  std::optional<PickPhase> lost_phase;
  /// The target's displacement relative to the palm from the end of closing to the last
  /// phase end at which it was still held [m]: the slip before it was lost (with lost_phase).
  std::optional<double> lost_slip;
  /// The part in the hand at the end when it is not the target (the cell's index), −1 none.
  int held_part = -1;
  /// The largest external force on the hand over the pick [N]: the vector sum of every
  /// contact force on the palm and the fingers (what a wrist force sensor or the arm's
  /// joint-torque estimate measures), averaged over the cell's collision-stop filter time.
  /// Empty when the cell cannot measure it.
  std::optional<double> peak_hand_force;
  /// How far short of the grasp pose the hand stopped at the end of the approach, along the
  /// approach direction [m]: 0 when it got there; more when it stalled on something it could
  /// not push aside (the arm's force limit). Empty when the cell cannot tell.
  std::optional<double> approach_shortfall;
  /// The phase in which the arm's collision stop tripped; set exactly when the result is
  /// blocked.
  std::optional<PickPhase> stop_phase;
  /// What the cell's outcome sensors read: the fingers' opening after the lift, the mass in the
  /// hand at the end of the transfer. The simulated cell reports the exact physical values
  /// (core::SenseOutcome adds each sensor's noise); a real cell its sensors' readings, with
  /// `success` its own verdict from them.
  SensorReadings readings;
  /// The pick's path and the cell time of its guarded phases, for its cycle time
  /// (core::PickCycleTime); `stopped` set for a pick the collision stop ended. Empty when the
  /// cell does not say.
  std::optional<PickPath> path;
};

/// What the cell is asked to execute: the grasp and which part the pipeline means to pick.
struct PickRequest {
  Grasp grasp;  ///< wrist at the grasp, in W, with preshape and grasp openings
  /// The intended part (the cell's index), −1 when unknown to the cell. The simulated cell needs
  /// it to judge success: with −1 the result is wrong-part when something is held, else missed.
  int target = -1;
  /// The arm's joint solution at the grasp [rad] when the pipeline solved it (a real cell may
  /// move to it directly); empty otherwise.
  std::vector<double> joints = {};
};

/// What a cell says of itself: enough for a client to set up the pipeline for it (part type,
/// gripper, bin, camera) and to draw its trials. Constant while the cell runs.
struct CellInfo {
  std::string name;        ///< as RobotCell::name()
  bool simulated = false;  ///< trials are `simulated` when true, `real` otherwise
  std::string part;        ///< the part type of its piles (a name in assets/parts)
  /// SHA-256 (hex) of the part's mesh file as the cell knows it; empty when it does not say.
  std::string part_mesh_sha256;
  int num_parts = 0;  ///< parts per pile; 0 when the cell cannot tell
  BinModel bin;
  GripperModel gripper;
  PinholeCamera camera;          ///< the depth camera's intrinsics
  Pose X_WC = Pose::Identity();  ///< the camera in W (hand–eye calibrated for a wrist camera)
  /// What fixes how the cell executes a pick (for the simulated cell, the SHA-256 of
  /// sim::CellDescription): stored with each trial, so that a replay can tell the cell changed.
  /// Empty when the cell cannot say.
  std::string digest;
  /// A simulated cell's settings (sim::CellSettingsJson): with the part, gripper and bin, what
  /// rebuilds the cell exactly for a replay. Empty for other cells and in older stores.
  std::string settings_json;
};

/// What a simulated cell knows of its last capture and a sensor cannot.
struct CaptureTruth {
  std::vector<Pose> X_WO;           ///< every part of the pile in W, set-aside ones included
  std::vector<int32_t> pixel_part;  ///< per pixel of the frame: the part it shows, or < 0
};

/// A picking cell. Implementations are not thread-safe: one caller at a time.
class RobotCell {
 public:
  virtual ~RobotCell();
  /// A short human-readable name ("simulated MuJoCo cell", "hironx@192.168.0.10").
  virtual std::string name() const = 0;
  /// The gripper the cell carries.
  virtual const GripperModel& gripper() const = 0;
  /// The cell's description (CellInfo).
  virtual CellInfo Describe() const = 0;
  /// Starts a new pile: the simulated cell drops one from `seed`; a real cell has its bin
  /// refilled (and may ignore the seed). An error value when it cannot.
  virtual Result<Unit> NewPile(uint64_t seed) = 0;
  /// Which of the pile's parts (the cell's indices) are still in the bin; empty when the cell
  /// cannot tell (a real cell without a bin-empty sensor).
  virtual std::optional<std::vector<bool>> KnownPartsInBin() const { return std::nullopt; }
  /// The ground truth of the last capture (read it before Execute changes the pile); empty for
  /// a real cell.
  virtual std::optional<CaptureTruth> LastCaptureTruth() const { return std::nullopt; }
  /// Captures one depth frame with its intrinsics and camera pose in W. Failure (sensor
  /// unplugged, timeout) is an error value.
  virtual Result<DepthImage> Capture() = 0;
  /// Moves approach → preshape → grasp, closes, lifts and moves out of the box, and reports.
  /// An error value means the cell could not run the motion at all (not that the pick failed).
  virtual Result<PickOutcome> Execute(const PickRequest& request) = 0;
  /// Asks a running Execute to stop as soon as the cell can (the operator stopped): it then
  /// returns an error value. Thread-safe; does nothing when nothing runs or the cell cannot
  /// stop mid-pick (the simulated cell finishes its pick).
  virtual void Cancel() {}
  /// Calls `observer` with each phase of an Execute as it begins and its time since the
  /// approach started [s], on the thread that called Execute; an empty observer stops it. A
  /// cell that cannot tell its phases never calls it.
  virtual void SetPhaseObserver(std::function<void(PickPhase, double)> observer) { (void)observer; }
};

}  // namespace binpick::core
