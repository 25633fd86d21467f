#pragma once
/// @file
/// Picking trials on the simulated cell through the live pipeline (core/pipeline): capture,
/// decide, execute, and one store record per trial with everything the GUI needs. Piles are
/// picked until the bin is empty (or, with `fresh_pile`, one pile per trial). The simulator's
/// ground truth is attached to the record (true poses, the target's identity for judging the
/// pick) but never seen by the pipeline.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/discriminator.h"
#include "core/outcome_sensor.h"
#include "core/pipeline/picking_pipeline.h"
#include "core/sim/simulated_cell.h"
#include "storage/store.h"

namespace binpick::app {

/// How trials choose.
struct PickMode {
  bool training = true;                                ///< α = β = 0, by stability index
  const core::Discriminator* discriminator = nullptr;  ///< discriminator mode; not owned
  std::optional<int64_t> model_id;                     ///< the discriminator's id in the store
  bool stop_on_predicted_failure = false;              ///< record as skipped instead of executing
  core::ChoiceRule rule = core::ChoiceRule::kIndex;    ///< discriminator mode: how it chooses
  bool fresh_pile = false;                             ///< a new pile for every trial
  /// Each pile is a bin picked until it ends (binpick clear; docs/robot-cell.md#emptying-a-bin):
  /// the bin's end and what remains are recorded. Not with fresh_pile. On the same pile (clear,
  /// or without fresh_pile), after a pick the outcome sensor read as failed on a region of the
  /// pile the pick left as it was (core::RegionChange within `pile_change`), its grasp and those
  /// near it (`near`) are not chosen again on that pile.
  bool clear = false;
  core::PileChangeThresholds pile_change;
  core::GraspNeighbourhood near;
  /// How a simulated cell's picks are labelled (docs/robot-cell.md#the-outcome-sensor); a real
  /// cell labels its own.
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;
  /// Incremental perception (docs/perception.md#incremental-perception): after a pick from the
  /// same pile, a segment that is mostly an earlier one keeps its earlier pose (or, when the
  /// pick changed it, tracks it), judged again on the new frame; the rest is estimated from
  /// scratch. The first capture of a pile runs the whole pipeline.
  bool incremental = false;
};

/// How a bin's picking ended and what was left (PickMode::clear).
struct BinSummary {
  core::BinEnd end = core::BinEnd::kInterrupted;
  std::optional<int> parts;          ///< in the bin after the drop, where the cell knows
  std::optional<int> parts_left;     ///< in the bin at the end, where the cell knows
  std::optional<int> parts_visible;  ///< of them, with ≥ kVisiblePixels pixels in the last frame
  int exclusions = 0;                ///< failed grasps excluded (PickMode::clear)
  /// A part left in the bin is visible when the last capture shows at least this many of its
  /// pixels (about 5 % of a part's footprint at the bin's floor).
  static constexpr int kVisiblePixels = 50;
};

/// One trial's record and what happened.
struct PickTrial {
  storage::TrialRecord record;
  bool executed = false;
  bool success = false;         ///< the simulator's judgement; a real cell's own verdict
  bool sensed_success = false;  ///< what the cell's outcome sensor reported (the label)
};

/// Runs trials one after the other. Not thread-safe (the cell is not).
class PickTrialRunner {
 public:
  /// @throws std::invalid_argument for null pointers.
  /// `cell_id`: the store's row of the cell's description, kept with every trial;
  /// `sensor_model`: the outcome sensor's noise and thresholds for the cell's part.
  PickTrialRunner(core::RobotCell* cell, const core::PickingPipeline* pipeline,
                  std::optional<int64_t> part_id, std::optional<int64_t> gripper_id, uint64_t seed,
                  std::optional<int64_t> cell_id, const core::OutcomeSensorModel& sensor_model);
  /// The next trial: on the current pile, or on a new one (from the runner's seed sequence)
  /// when there is none, the bin is empty, the last trial found nothing to pick or skipped, or
  /// `mode.fresh_pile`. @throws std::runtime_error when the cell fails.
  PickTrial Next(const PickMode& mode);
  /// Picks pile `index` of the runner's sequence (dropped from SplitMix64(seed + index)) from
  /// its drop: trials until the bin is empty, the pipeline finds nothing to pick or skips,
  /// kPicksPerPartLimit trials per part were made, or after one trial with `mode.fresh_pile`.
  /// Each trial goes to `sink` as it is made; a false return ends the pile there (the bin is
  /// then `interrupted`). What the pile's trials are depends on the seed, the index and the
  /// mode only. Returns how the bin ended and what was left (a cell that knows its parts is
  /// captured once more at the end when the last trial executed a pick). @throws like Next.
  BinSummary PickPile(int index, const PickMode& mode, const std::function<bool(PickTrial)>& sink);

  /// The arm and gripper whose speeds give each pick's cell time (timings "arm approach", …,
  /// "cycle"; docs/robot-cell.md#cycle-time).
  static inline const core::ArmClass kArmClass{};

  /// Trials of one pile at most: 4 per part a pile holds, so a pile whose parts the pipeline
  /// keeps failing to lift cannot hold a run forever.
  static constexpr int kPicksPerPartLimit = 4;

 private:
  core::RobotCell* cell_;
  core::CellInfo info_;  // with its digest
  const core::PickingPipeline* pipeline_;
  core::OutcomeSensorModel sensor_model_;
  std::optional<int64_t> part_id_, gripper_id_, cell_id_;
  uint64_t seed_;
  int piles_ = 0;
  std::optional<uint64_t> pile_seed_;
  int pile_pick_ = 0;
  // PickMode::clear: a grasp the sensor read as failed, with the frame it was chosen on
  struct FailedGrasp {
    core::Grasp grasp_W;
    core::DepthImage frame;
  };
  std::optional<FailedGrasp> failed_;  // the last pick's, judged at the next capture
  std::vector<FailedGrasp> excluded_;  // on the pile as it still is
  int exclusions_ = 0;                 // made on this pile
  std::optional<int> parts_at_drop_;   // in the bin after the drop
  // PickMode::incremental: the pile's last frame, segments and estimates
  struct Perceived {
    core::DepthImage frame;
    std::vector<core::Segment> segments;
    std::vector<std::optional<core::PoseEstimate>> estimates;
  };
  std::optional<Perceived> perceived_;
  void UpdateExclusions(const PickMode& mode, const core::DepthImage& frame);
  std::optional<int> PartsInBin() const;
  std::optional<int> VisibleParts() const;
};

/// The SHA-256 of the cell's description (sim::CellDescription), stored with each trial.
std::string CellDigest(const sim::CellConfig& config);
/// The cell's description with its digest: the cell's own, or CellDigest for an in-process
/// simulated cell, which also gives its settings (sim::CellSettingsJson).
core::CellInfo DescribeWithDigest(const core::RobotCell& cell);

/// What the cell measured of an executed pick as a store record, with the first cause named
/// by core::NameFirstCause from the trial's poses (the chosen target's error against the
/// truth, modulo the part's `symmetry`) and contacts. `part_of_pose` is the cell's part index
/// of each of the trial's poses; `target` the cell's index of the part the pick meant to take.
/// The digest is left empty.
storage::PickRecord PickRecordOf(const core::PickOutcome& outcome, const storage::TrialRecord& r,
                                 const std::vector<int>& part_of_pose, int target,
                                 const core::PartSymmetry& symmetry);

/// Selection's verdict on every candidate as store records (fate, subset, features,
/// prediction by `model_id`, IK joints when `joints` is not empty).
std::vector<storage::CandidateRecord> CandidateRecords(
    const std::vector<core::GraspCandidate>& candidates,
    const std::vector<core::CandidateEvaluation>& evaluations,
    const std::vector<std::vector<double>>& joints, std::optional<int64_t> model_id);

/// The cell's contacts as store records: each names the trial's pose whose part (the cell's
/// index, `part_of_pose`) it touched, or −1. The palm's contacts are kept (finger 0).
std::vector<storage::ContactRecord> ContactRecords(const std::vector<core::FingerContact>& contacts,
                                                   const std::vector<int>& part_of_pose);

/// The pipeline's configuration for the simulated cell `cell` and a grasp database. With
/// `frame_perception`, the depth frame is segmented by its pixel grid (core::SegmentFrame) and
/// poses are ranked by the whole frame (PoseEstimationConfig::frame_ranking).
core::PipelineConfig PipelineConfigFor(const core::CellInfo& cell, const core::PartModel& part,
                                       const std::vector<core::GraspRecord>& grasps,
                                       bool frame_perception = false);
/// PipelineConfigFor the simulated cell's description and part.
core::PipelineConfig SimPipelineConfig(const sim::SimulatedCell& cell,
                                       const std::vector<core::GraspRecord>& grasps,
                                       bool frame_perception = false);

}  // namespace binpick::app
