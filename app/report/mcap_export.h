#pragma once
/// @file
/// A store's trials as one MCAP file that Foxglove (and any MCAP reader: rerun, ROS 2 tools)
/// opens without configuration (docs/interop.md). Each trial has a slot of the timeline, in
/// trial order from the first trial's creation time, in which it publishes:
/// - /trial: the trial as JSON (TrialJson: outcome, label and its history, first cause, sensor
///   readings, features, poses, predictions);
/// - /tf: foxglove.FrameTransforms from "world" to "camera", "grasp" (the executed wrist pose)
///   and "part_K" (each estimated pose K);
/// - /camera/depth and /camera/calibration: the depth frame (foxglove.RawImage, 16UC1) and its
///   pinhole camera, in "camera";
/// - /points/cloud and /points/swept_volume_points: the cloud as the report colours it
///   (foxglove.PointCloud, in "world");
/// - /scene/<layer>: the report's 3D scene (bin, estimated and true poses, gripper, swept
///   volumes, grasp axes, candidates by fate) as foxglove.SceneUpdate, a topic a layer.
/// With replays, a simulated pick that replays is also animated in its slot at the
/// simulator's pace: /replay/<layer> (the parts, the touched ones marked, and the gripper) and
/// /replay/state (time, phase, contacts so far).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "app/workflows/progress.h"
#include "storage/mcap.h"
#include "storage/store.h"

namespace binpick::app {

struct McapExportOptions {
  storage::McapCompression compression = storage::McapCompression::kZstd;
  /// Replay each executed simulated pick and animate it (about a second of simulation a pick).
  bool replay = false;
  int replay_every_steps = 20;  ///< a replay frame every this many simulator steps
};

/// What an export wrote.
struct McapExportReport {
  int trials = 0;
  int replayed = 0;                       ///< picks animated
  std::vector<std::string> not_replayed;  ///< why the others were not, one line each
  uint64_t messages = 0;
  uint32_t chunks = 0;
  uint64_t bytes = 0;  ///< of the file
};

/// Writes `trial_ids` (in that order) of `store` to `out`, atomically: on any failure nothing
/// is left at `out`. Progress is reported after each trial; a cancelled run writes nothing.
/// @throws std::invalid_argument for an unknown trial id or an empty list (naming it);
///   std::runtime_error when the file cannot be written, a trial's data is damaged, or the run
///   was cancelled.
McapExportReport ExportMcap(storage::Store& store, const std::vector<int64_t>& trial_ids,
                            const std::filesystem::path& out, const McapExportOptions& options,
                            const RunControl& control = {});

}  // namespace binpick::app
