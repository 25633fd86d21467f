#pragma once
/// @file
/// The simulated picking cell: a MuJoCo 2.2.2 bin of one part type, an Xtion PRO-like depth
/// sensor above it and the two-finger gripper on a motion-capture body. Implements
/// core::RobotCell. Nothing of MuJoCo appears here. World frame W: z up, origin at the centre of
/// the bin floor's top face, metres. docs/robot-cell.md describes the physics and its settings.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/bin_model.h"
#include "core/depth_sensor.h"
#include "core/geometry.h"
#include "core/gripper_model.h"
#include "core/part_model.h"
#include "core/result.h"
#include "core/robot_cell.h"

namespace binpick::sim {

/// The bin (core/bin_model.h).
using BinModel = core::BinModel;

/// MuJoCo's physics settings (docs/robot-cell.md says why each).
struct PhysicsSettings {
  double timestep = 0.001;  ///< [s]
  double impratio = 10;
  int noslip_iterations = 3;
  double finger_kp = 300;          ///< finger position servo gain [N/m]
  double finger_force_limit = 15;  ///< per finger [N]; closing drives each finger against it
  /// The fingers' free closing speed, each [m/s]: the finger joints' damping is
  /// finger_force_limit / finger_speed, so a finger driven with its full force moves at this
  /// speed until it meets something and then presses with the full force at once. An electric
  /// parallel gripper's jaws close at 20–150 mm/s; docs/robot-cell.md says why 50 mm/s.
  double finger_speed = 0.05;
  double weld_time_constant = 0.01;  ///< palm–mocap weld solref [s]
  /// The arm's joint-torque limit as a force at the hand [N]: the approach advances only while
  /// the external force on the hand (averaged as for the stop) is below it, so a hand that
  /// lands on something it cannot push aside stalls there and closes short of the grasp; 0: no
  /// limit, the palm follows its path whatever it meets. docs/robot-cell.md says why 15 N.
  double arm_force_limit = 15;
  /// The arm's collision stop: the pick is abandoned where it stands (result blocked) when the
  /// external force on the hand, averaged over stop_filter_time, exceeds this [N]; 0: no stop,
  /// docs/robot-cell.md says why 50 N.
  double stop_force = 50;
  double stop_filter_time = 0.01;  ///< the stop's moving-average window [s]
};

/// The motion of one pick (speeds and durations in cell time).
struct PickMotion {
  double approach_speed = 0.1;  ///< approach pose → grasp pose [m/s]
  double close_time = 0.65;   ///< fingers closing [s]: 28 mm at finger_speed, then 0.09 s to settle
  double lift_height = 0.15;  ///< straight up after closing [m]
  double lift_time = 0.6;     ///< [s]
  double transfer_distance = 0.30;  ///< then along +x, out of the bin [m]
  double transfer_time = 0.8;       ///< [s]
  double hold_time = 0.2;           ///< still, before judging [s]
};

/// Everything that defines the cell. Constant once the cell is made.
struct CellConfig {
  core::GripperModel gripper;
  core::PartModel part;  ///< the part type of the pile (with its mesh)
  BinModel bin;
  core::DepthSensorModel sensor;
  core::Pose X_WC = DefaultCameraPose();  ///< the sensor, in W
  int num_parts = 9;                      ///< parts per pile (the paper's 9)
  PhysicsSettings physics;
  PickMotion motion;
  double settle_time_limit = 3.0;     ///< stop settling after this much cell time [s]
  double settle_speed = 0.01;         ///< settled when every part moves slower [m/s] …
  double settle_angular_speed = 0.1;  ///< … and turns slower [rad/s] for 50 steps
  double drop_height = 0.01;          ///< gap between stacked parts when dropping [m]
  double drop_spread = 0.6;           ///< drop positions span this fraction of the free floor

  /// Straight down onto the bin from 0.6 m above its floor, image x along W's x.
  static core::Pose DefaultCameraPose();
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Where the time of the last pile or pick went (wall-clock seconds).
struct CellTimings {
  double settle = 0;   ///< dropping and settling the pile
  double capture = 0;  ///< rendering the depth frame
  double execute = 0;  ///< the pick's physics
  int settle_steps = 0;
  int execute_steps = 0;
  int peak_contacts = 0;        ///< most contacts in one step so far
  int peak_constraints = 0;     ///< most constraint rows in one step so far
  double peak_stack_bytes = 0;  ///< most of MuJoCo's stack used so far [bytes]
};

/// The cell's state at one step of a pick, for replays that draw it.
struct PickFrame {
  double time = 0;  ///< since the approach started [s]
  core::PickPhase phase = core::PickPhase::kApproach;
  core::Pose X_WP = core::Pose::Identity();  ///< the palm body [W]
  double opening = 0;                        ///< the fingers' inner-face distance [m]
  std::vector<core::Pose> X_WO;              ///< every part, set-aside ones included [W]
  /// Contacts with neighbours first seen since the previous frame (FingerContact::part is the
  /// cell's index; force and move are filled in at the phase's end, not here).
  std::vector<core::FingerContact> new_contacts;
};

/// The simulated cell. Deterministic: the same config and seeds give the same piles, frames
/// and outcomes, bit for bit, on the same machine and build.
class SimulatedCell final : public core::RobotCell {
 public:
  /// Builds the MuJoCo model. An error value when MuJoCo refuses it (its message included).
  /// @throws std::invalid_argument for an invalid config.
  static core::Result<std::unique_ptr<SimulatedCell>> Create(const CellConfig& config);
  ~SimulatedCell() override;
  SimulatedCell(const SimulatedCell&) = delete;
  SimulatedCell& operator=(const SimulatedCell&) = delete;

  std::string name() const override { return "simulated MuJoCo cell"; }
  const core::GripperModel& gripper() const override { return config_.gripper; }
  /// Renders the depth frame of the current pile; noise drawn from the pile's seed and the
  /// number of captures made of it.
  core::Result<core::DepthImage> Capture() override;
  /// Executes the pick on the current pile, which keeps what the pick did to it: a part out
  /// of the bin afterwards is set aside on the floor beyond the camera's view. An error value
  /// when the target is no longer in the bin or MuJoCo flagged the simulation.
  /// @throws std::invalid_argument for a non-finite grasp, an opening the gripper cannot make
  ///   or a target index out of range.
  core::Result<core::PickOutcome> Execute(const core::PickRequest& request) override;

  /// Drops config.num_parts parts at poses drawn from `seed` into the bin and settles them.
  /// An error value when MuJoCo flagged the simulation (a full contact buffer, bad numbers);
  /// the pile is then still there, as it came out.
  core::Result<core::Unit> NewPile(uint64_t seed) override;
  /// The cell's description; `digest` is left empty (app::CellDigest computes it).
  core::CellInfo Describe() const override;
  std::optional<std::vector<bool>> KnownPartsInBin() const override { return PartsInBin(); }
  /// The part poses now and the last capture's per-pixel part ids.
  std::optional<core::CaptureTruth> LastCaptureTruth() const override;
  /// Places parts at the given poses (at most config.num_parts; the others are set aside),
  /// then settles them if asked. For tests and replay; `seed` seeds the sensor noise only.
  /// @throws std::invalid_argument for too many or non-finite poses.
  core::Result<core::Unit> SetPile(const std::vector<core::Pose>& X_WO, uint64_t seed, bool settle);
  /// Returns the pile to its state right after NewPile or SetPile.
  void RestorePile();

  /// Calls `observer` with the cell's state every `every_steps` steps of each Execute (and
  /// after its last step); an empty observer stops it. Observing does not change the physics.
  /// @throws std::invalid_argument for every_steps < 1.
  void SetFrameObserver(std::function<void(const PickFrame&)> observer, int every_steps);
  void SetPhaseObserver(std::function<void(core::PickPhase, double)> observer) override {
    phase_observer_ = std::move(observer);
  }

  const CellConfig& config() const { return config_; }
  /// The seed of the current pile.
  uint64_t pile_seed() const { return pile_seed_; }
  /// Ground-truth poses of every part of the pile, in W (including parts set aside).
  std::vector<core::Pose> PartPoses() const;
  /// Which parts are still in the bin.
  std::vector<bool> PartsInBin() const;
  /// The last capture with its per-pixel part ids (−1 no return, −2 bin, −3 floor); empty
  /// before the first capture.
  const core::DepthFrame& last_frame() const { return last_frame_; }
  /// For each part, the fraction of the pixels it would cover alone in the last capture's
  /// view that show it in that capture (0 for parts out of the bin or out of view; empty before
  /// the first capture). Ground truth for "how visible": a real sensor cannot know it.
  std::vector<double> VisibleFractions() const;
  const CellTimings& timings() const { return timings_; }

  /// The current scene as a self-contained MuJoCo model file (MJCF) that MuJoCo's own tools
  /// load. With `mesh_file` non-empty, each part also gets a visual-only mesh geom reading that
  /// file (next to the MJCF).
  std::string SceneMjcf(const std::string& mesh_file) const;

 private:
  struct Impl;
  class PickRun;  // one Execute's simulation (simulated_cell.cc)
  explicit SimulatedCell(const CellConfig& config);
  void RecordPeaks();
  CellConfig config_;
  std::unique_ptr<Impl> impl_;
  uint64_t pile_seed_ = 0;
  int captures_ = 0;
  core::DepthFrame last_frame_;
  CellTimings timings_;
  std::function<void(const PickFrame&)> observer_;
  std::function<void(core::PickPhase, double)> phase_observer_;
  int observe_every_ = 1;
};

/// The MJCF text of a cell with the parts at X_WO (the cell's own model, and what SceneMjcf
/// writes). Exposed for tests.
std::string CellMjcf(const CellConfig& config, const std::vector<core::Pose>& X_WO,
                     const std::string& mesh_file);

/// The text that fixes how the cell executes a pick: its MJCF with every part set aside (the
/// gripper, the part's mesh and mass, the bin, the physics), the pick's motion and the settling
/// thresholds. Its digest is stored with each simulated trial, so that a replay can tell that
/// the cell changed since.
std::string CellDescription(const CellConfig& config);

}  // namespace binpick::sim
