#pragma once
/// @file
/// What picking a bin until it is empty needs beyond one decision
/// (docs/robot-cell.md#emptying-a-bin): grasps not to try again on a pile that a failed pick left
/// as it was, how much of a depth frame's region a pick changed, why a bin ended, and how long a
/// real arm takes for a pick (its cell time). World frame W, metres, seconds.

#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/enum_names.h"
#include "core/gripper_model.h"

namespace binpick::core {

/// How near in pose space a candidate must be to a failed grasp to be excluded with it.
struct GraspNeighbourhood {
  double position = 0.010;  ///< wrist positions at most this far apart [m]
  double angle = 0.26;      ///< wrist orientations at most this far apart [rad] (15°)
};

/// Whether grasps `a` and `b` are within `near` of each other: wrist positions within
/// near.position and orientations within near.angle, where a two-finger gripper turned by π
/// about its approach axis (G's z) is the same grasp. @throws std::invalid_argument for a
/// negative or non-finite bound.
bool NearGrasp(const Grasp& a, const Grasp& b, const GraspNeighbourhood& near = {});

/// Whether `g` is near any of `failed` (NearGrasp).
bool NearAnyGrasp(const Grasp& g, std::span<const Grasp> failed,
                  const GraspNeighbourhood& near = {});

/// How much of a region of the frame changed between two captures by the same camera.
struct DepthChange {
  int pixels = 0;   ///< pixels of the region (with a return in the earlier frame)
  int changed = 0;  ///< of them, without a return in the later one or with a depth that moved
  /// changed / pixels; 0 for an empty region.
  double fraction() const { return pixels > 0 ? static_cast<double>(changed) / pixels : 0.0; }
};

/// The thresholds of "the pick left the pile as it was" (docs/robot-cell.md#emptying-a-bin).
struct PileChangeThresholds {
  /// The region: pixels whose point (in the earlier frame) lies within this horizontal distance
  /// of the failed grasp's wrist position [m]; about a part's length.
  double radius = 0.05;
  /// A pixel changed when its depth moved by more than this [m]: 6σ of the difference of two
  /// captures at 0.6 m (the sensor's σ(z) = 1.43e-3 z², 0.5 mm there, quantised to 1 mm).
  double depth_tolerance = 0.003;
  /// The pile is as it was when at most this fraction of the region changed.
  double max_changed_fraction = 0.05;
};

/// The change of the region of `before` around `centre_W` in `after`. @throws
/// std::invalid_argument when the frames differ in camera, size, unit or pose, or for a
/// negative radius or tolerance.
DepthChange RegionChange(const DepthImage& before, const DepthImage& after,
                         const Eigen::Vector3d& centre_W, const PileChangeThresholds& thresholds);

/// Why a bin's picking ended.
enum class BinEnd {
  kEmpty,            ///< no part left in the bin
  kNothingPickable,  ///< no candidate reachable and clear of the box; with a model, none
                     ///< predicted to succeed
  kNeedsPerson,      ///< every candidate left was excluded after failed picks
  kPickLimit,        ///< the bin's pick limit was reached
  kInterrupted,      ///< the run ended (Ctrl-C, the GUI's Stop) while the bin was being picked
};
inline constexpr EnumNames<BinEnd, 5> kBinEndNames{{{{BinEnd::kEmpty, "empty"},
                                                     {BinEnd::kNothingPickable, "nothing-pickable"},
                                                     {BinEnd::kNeedsPerson, "needs-a-person"},
                                                     {BinEnd::kPickLimit, "pick-limit"},
                                                     {BinEnd::kInterrupted, "interrupted"}}}};

/// The speeds of a class of arm and gripper, for a pick's cell time
/// (docs/robot-cell.md#cycle-time). The defaults: a UR5e-class six-axis arm (1 m/s tool speed, 2.5
/// m/s² in free moves; its data sheet gives 1 m/s typical and 180°/s per joint) and an electric
/// parallel gripper of the Robotiq 2F-85 class (150 mm/s closing speed).
struct ArmClass {
  double tool_speed = 1.0;  ///< cruise speed of free moves [m/s]
  double tool_accel = 2.5;  ///< acceleration and deceleration of free moves [m/s²]
  double settle = 0.05;     ///< at the end of each free move, before the next motion [s]
  double release = 0.25;    ///< opening the fingers over the place station [s]
  /// The depth sensor's capture [s] (a structured-light camera of the Zivid or Photoneo class
  /// takes 0.1–0.5 s). The camera is fixed above the bin: it captures the next frame as soon
  /// as the arm is out of its view, on the arm's last leg to the place station.
  double capture = 0.3;
  /// The place station: beside the bin, out of the camera's view, at the lift's height above
  /// the bin floor [m, W]. Its approach is where the arm waits while the camera captures.
  Eigen::Vector3d place_W{0.55, 0.0, 0.25};
};

/// The time of a free move of `distance` metres with a trapezoidal speed profile (a triangular
/// one when it never reaches the cruise speed), plus the arm's settle time; 0 for no distance.
double FreeMoveSeconds(const ArmClass& arm, double distance);

/// One pick's path and the time its guarded phases took on the cell (the simulated cell's
/// motion: approach, close, lift, carry out of the bin).
struct PickPath {
  Eigen::Vector3d approach_W;  ///< the approach pose's wrist position, above the grasp
  Eigen::Vector3d lifted_W;    ///< the wrist at the end of the lift
  Eigen::Vector3d carried_W;   ///< the wrist at the end of the carry out of the bin
  double approach = 0;         ///< approach pose → grasp, guarded [s]
  double close = 0;            ///< the fingers closing [s]
  double lift = 0;             ///< [s]
  double carry = 0;            ///< the carry out of the bin and the hold [s]
  /// The pick ended early: the collision stop in the approach or the closing (the arm backs
  /// out at the approach speed and returns), or the outcome sensor read nothing in the hand
  /// after the lift (the arm returns from the lift; nothing is carried to the place station).
  bool stopped = false, empty_after_lift = false;
};

/// A pick's cell time by stage [s]: the arm from the place station's approach (where the
/// previous pick left it) to the approach pose and down to the grasp; closing; the lift; the
/// carry and the free move to the place station with the release; the move back to where the
/// camera is clear; the capture's part that leg does not hide. The decision is counted by the
/// caller, in series.
struct CycleTime {
  double approach = 0, close = 0, lift = 0, transfer = 0, back = 0;
  /// The part of the next frame's capture the arm's last leg (the free move to the place
  /// station and the release, or the move back) does not hide.
  double capture = 0;
  double total() const { return approach + close + lift + transfer + back + capture; }
};

/// The cell time of `path` for `arm`.
CycleTime PickCycleTime(const ArmClass& arm, const PickPath& path);

}  // namespace binpick::core
