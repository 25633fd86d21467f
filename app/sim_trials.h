#pragma once
/// @file
/// Training-mode trials on the simulated cell (paper IV-B: α = β = 0, no discriminator, choose by
/// stability index), written as store records. Reachability is the pipeline's: inverse
/// kinematics of the arm at the approach and grasp poses, and no collision of the fingers or
/// palm with the bin along the approach and at the grasp. Until the pipeline's perception exists
/// (its own issue), one stand-in is used and recorded as such in each trial: the poses are the
/// simulator's ground truth of every part in the bin at least `min_visible` visible (error 0).

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/arm_kinematics.h"
#include "core/features.h"
#include "core/grasp_selection.h"
#include "core/robot_cell.h"
#include "core/sim/simulated_cell.h"
#include "core/target_surface.h"
#include "storage/store.h"

namespace binpick::app {

/// What the training trials need; made once per run.
struct SimTrialSetup {
  sim::SimulatedCell* cell = nullptr;     ///< not owned
  std::vector<core::GraspRecord> grasps;  ///< the part's database
  std::optional<int64_t> part_id;         ///< in the store, if any
  std::optional<int64_t> gripper_id;
  double min_visible = 0.5;
};

/// One trial's record, and whether a grasp was executed at all.
struct SimTrial {
  storage::TrialRecord record;
  bool executed = false;
  core::PickOutcome outcome;
  int candidates = 0;
  int reachable = 0;
};

/// Runs trials on fresh piles (one per seed). Not thread-safe (the cell is not).
class SimTrialRunner {
 public:
  /// @throws std::invalid_argument for a null cell or an empty grasp database.
  explicit SimTrialRunner(SimTrialSetup setup);
  ~SimTrialRunner();
  /// A new pile from `seed`, captured, a candidate chosen in training mode and executed.
  /// @throws std::runtime_error when the cell fails (MuJoCo flagged the simulation).
  SimTrial Run(uint64_t seed);
  /// The arm reaches the grasp and its approach pose, and the gripper misses the bin.
  bool Reachable(const core::Grasp& grasp_W) const;

 private:
  SimTrialSetup setup_;
  core::FeatureExtractor extractor_;
  std::unique_ptr<core::TargetSurface> surface_;
  core::TriangleMesh bin_mesh_;
  core::ArmKinematics arm_;
};

}  // namespace binpick::app
