#pragma once
/// @file
/// Replaying stored simulated picks: the pile rebuilt from its seed, the earlier picks of that
/// pile executed again in order, then the trial's own grasp; and the repeatability of a pick
/// under small perturbations, from which the ceiling of any discriminator follows
/// (docs/failures.md).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/sim/simulated_cell.h"
#include "storage/store.h"

namespace binpick::app {

/// A cell brought to the moment right before a stored trial's pick.
struct ReplaySetup {
  storage::TrialRecord trial;  ///< the trial, without sensor data (LoadCapture: with its depth)
  sim::CellConfig config;      ///< its cell, from the store's part and gripper
  std::vector<storage::TrialRecord> earlier;  ///< the pile's earlier picks, in order
  std::unique_ptr<sim::SimulatedCell> cell;   ///< made by StartReplay
};

/// Rebuilds the cell of a stored simulated trial (the store's part and gripper) and brings it
/// to the moment before the trial's pick. Expected failures as values, each one line naming
/// the trial: an unknown id, a trial that is not simulated or was not executed, one recorded
/// without what replay needs (stores older than schema 4), a cell whose description changed
/// since (its digest differs), an earlier pick of the pile missing from the store.
/// With `on_current_cell`, a trial recorded on a cell whose description has changed since is
/// replayed on the cell as it is now (with the arm's default limits): what the change does to
/// that pick.
core::Result<ReplaySetup> PrepareReplay(const storage::Store& store, int64_t trial_id,
                                        bool on_current_cell = false);
/// PrepareReplay's reading of the store alone (no cell yet): safe to run StartReplay on
/// another thread afterwards.
core::Result<ReplaySetup> LoadReplay(const storage::Store& store, int64_t trial_id,
                                     bool on_current_cell = false);
/// LoadReplay's reading for a trial whose pile is rebuilt up to its capture only: any status
/// (a trial that found nothing to pick, a skipped one), the cell judged by the store's row of
/// it when the trial executed nothing; the trial is read with its stored depth frame. StartReplay
/// then brings the cell to the moment before the trial's capture.
core::Result<ReplaySetup> LoadCapture(const storage::Store& store, int64_t trial_id);
/// Makes the cell of a loaded setup, a new pile from the trial's seed, and executes the pile's
/// earlier picks. An error value when the cell fails.
core::Result<core::Unit> StartReplay(ReplaySetup& setup);

/// A replayed pick against the stored one.
struct ReplayComparison {
  core::PickOutcome outcome;             ///< the replayed outcome
  std::vector<std::string> differences;  ///< empty when reproduced
  bool reproduced() const { return differences.empty(); }
};

/// Executes the trial's grasp on the prepared cell and compares the outcome and contacts with
/// the stored ones. `observer`, when given, sees the pick every `every_steps` steps.
/// @throws std::runtime_error when the cell fails.
ReplayComparison ReplayPick(ReplaySetup& setup,
                            const std::function<void(const sim::PickFrame&)>& observer = {},
                            int every_steps = 20);

/// Perturbations of a repeated pick.
struct RepeatSettings {
  double pose_noise_m = 0.0005;  ///< σ of the grasp's translation about the target [m]
  double pose_noise_rad = 0.01;  ///< σ of its rotation about the target's centre [rad]
  double pile_noise_m = 0.0005;  ///< σ of each part's start before the pile settles [m]
  double pile_noise_rad = 0.01;  ///< … and of its turn [rad]
  int repeats = 10;
  uint64_t seed = 1;
};

/// The success fraction of a stored pick executed `repeats` times on its pile settled from a
/// perturbed start, the grasp perturbed each time (seeded by settings.seed and the trial id).
/// @throws std::runtime_error when the cell fails.
double RepeatPick(ReplaySetup& setup, const RepeatSettings& settings);

/// What repeated picks say of any discriminator that sees the scene before the grasp.
struct Ceiling {
  double accuracy = 0;  ///< mean of max(p, 1 − p)
  /// (rate of predicting success, precision) when the picks of the highest p are predicted
  /// to succeed, for rates k / n, k = 1 … n.
  std::vector<std::pair<double, double>> precision_at_rate;
  double base_rate = 0;  ///< mean p
};
/// The ceiling from each pick's success fraction p. @throws std::invalid_argument when empty.
Ceiling CeilingOf(const std::vector<double>& p);

}  // namespace binpick::app
