#pragma once
/// @file
/// Runs of picking trials through the live pipeline on the simulated cell, shared by `collect`,
/// `pick`, `experiment`, `demo` and the GUI's Run panel: the rig (cell, pipeline, and the part
/// and gripper rows of a store), trials written one at a time, Ctrl-C ending a run after the
/// current trial, and a tally for the summary.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "app/pick_trials.h"
#include "app/sim_util.h"
#include "core/evaluation.h"
#include "storage/formats.h"

namespace binpick::app {

/// The cell, the pipeline, and the part and gripper rows of a run.
struct Rig {
  sim::CellConfig config;
  storage::GraspDatabaseFile db;
  std::vector<uint8_t> mesh;
  std::unique_ptr<sim::SimulatedCell> cell;
  std::unique_ptr<core::PickingPipeline> pipeline;
  int64_t part_id = 0;
  int64_t gripper_id = 0;
};

/// Reads the part and its grasp database and builds the cell and the pipeline (`perception`:
/// "cloud" or "frame"): everything that can fail on bad input, before any store is touched.
/// @throws std::runtime_error naming what could not be read.
Rig MakeRig(const std::string& part, const std::string& perception);

/// Sets the rig's part row (added once per store, with its grasp database) and gripper row.
void AddToStore(Rig& rig, storage::Store& store);

/// What a run did, for its summary.
struct Tally {
  int trials = 0, executed = 0, successes = 0, nothing = 0, skipped = 0;
  std::vector<int64_t> executed_ids;
  core::ConfusionMatrix confusion;  ///< prediction of the executed grasp against the outcome
  std::map<std::string, std::vector<double>> timings;  ///< per stage, per trial [s]
  std::vector<double> candidates, accepted_poses;      ///< per trial
  double seconds = 0;                                  ///< wall time of the run
  bool interrupted = false;  ///< Ctrl-C ended the run; a caller with more runs to make stops
};

/// Writes the trial with its chooser's verdict (the model's prediction of the executed grasp);
/// returns its id. The one write of collect, pick, experiment, demo and the GUI's Run panel.
int64_t StoreTrial(storage::Store& store, const PickTrial& trial);

/// Runs trials into `store` until `n` picks were executed (`count_executed`) or `n` trials
/// were made, Ctrl-C (after the current trial, nothing lost), or 20 n + 20 trials (a pile the
/// pipeline cannot read ends the run). `on_trial`, when given, sees each trial and its id.
/// After Ctrl-C the tally says `interrupted`, and a command of several runs makes no more.
/// Shows a progress bar named `what` on a terminal.
Tally RunTrials(storage::Store& store, PickTrialRunner& runner, const PickMode& mode, int n,
                bool count_executed, const std::string& what,
                const std::function<void(const PickTrial&, int64_t)>& on_trial = {});

/// One line of counts and rate, one of median sizes and stage times.
void PrintTally(const Tally& t, const std::string& what);

}  // namespace binpick::app
