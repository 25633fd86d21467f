#pragma once
/// @file
/// A picking run as a job another thread runs and watches: the GUI's Run panel. It runs
/// through the same engine as `collect` and `pick` (PickCrew), so a request gives the trials
/// the command line gives for the same seed and settings. The job opens its own store
/// connection (SQLite WAL: the GUI keeps reading and relabelling meanwhile) and ends after the
/// current trial when cancelled, with every trial so far written.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "app/workflows/parallel.h"
#include "app/workflows/picking_run.h"

namespace binpick::app {

/// What to run: `collect` (no model) or `pick --model` with the same options.
struct CellRunRequest {
  std::string store;
  std::string part = "l_bracket";
  int trials = 10;
  uint64_t seed = 1;
  std::optional<int64_t> model;  ///< discriminator mode with this model; training mode without
  bool stop_on_predicted_failure = false;
  core::ChoiceRule rule = core::ChoiceRule::kIndex;  ///< discriminator mode: how it chooses
  bool fresh_pile = false;
  Perception perception = kDefaultPerception;
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;  ///< a simulated cell's
  ArmLimits arm;                   ///< the simulated arm's limits (a remote cell has its own)
  int workers = DefaultWorkers();  ///< piles picked in parallel (one for a remote cell)
  /// The cell: empty for the simulated cell in process, or a grpc:// URL (docs/robot-cell.md).
  std::string cell;
};

/// Shared between the job and its watcher.
struct CellRunProgress {
  std::atomic<int> trials{0}, executed{0}, successes{0};
  /// Set by the watcher: stop after the current trial (written, as after Ctrl-C in `collect`);
  /// a remote cell's pick in progress is cancelled (and not written).
  std::atomic<bool> cancel{false};
  std::atomic<bool> done{false};  ///< set by the job last
  std::mutex mutex;
  std::string error;  ///< why the job stopped early (under `mutex`); empty on success
};

/// Runs the request on the calling thread, updating `progress`; never throws (an error ends
/// the job and is kept in progress.error).
void RunCellTrials(const CellRunRequest& request, CellRunProgress& progress);

}  // namespace binpick::app
