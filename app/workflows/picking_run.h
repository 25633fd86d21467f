#pragma once
/// @file
/// The run engine: runs of picking trials through the live pipeline, on the simulated cell or a
/// remote one, shared by `collect`, `pick`, `experiment`, `demo` and the GUI's Run panel: the
/// rig (cell, pipeline, and the part, gripper and cell rows of a store), piles picked in
/// parallel and written one trial at a time in pile order, a cancel token ending a run after
/// the current trial, progress reports, and a tally for the summary. It writes nothing to a
/// terminal.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/workflows/assets.h"
#include "app/workflows/progress.h"
#include "app/workflows/trial_runner.h"
#include "core/enum_names.h"
#include "core/evaluation.h"
#include "storage/formats.h"
#include "storage/store.h"

namespace binpick::app {

/// The cell, the pipeline, and the part and gripper rows of a run.
struct Rig {
  sim::CellConfig config;  ///< the in-process simulated cell's (unused for a remote cell)
  core::CellInfo info;     ///< the cell's description, with its digest
  storage::GraspDatabaseFile db;
  std::vector<uint8_t> mesh;
  std::string mesh_format = "stl";        ///< of `mesh`: "stl" or "ply"
  std::string part_json;                  ///< the part file's JSON, as the store keeps it
  std::unique_ptr<core::RobotCell> cell;  ///< the simulated cell, or a remote one
  std::unique_ptr<core::PickingPipeline> pipeline;
  int64_t part_id = 0;
  int64_t gripper_id = 0;
  int64_t cell_id = 0;  ///< the store's row of `info`
  /// The outcome sensor's noise and thresholds for the cell's gripper and part.
  core::OutcomeSensorModel sensor_model;
};

/// The simulated arm's force limits [N] (sim::PhysicsSettings; 0: none).
struct ArmLimits {
  double force_limit = sim::PhysicsSettings{}.arm_force_limit;  ///< the hand stalls beyond it
  double collision_stop = sim::PhysicsSettings{}.stop_force;    ///< the pick is abandoned
};

/// The rig of the in-process simulated cell of `part` with the arm's limits `arm`, without a
/// pipeline (a cell served to clients that plan themselves: `binpick cell serve`).
/// @throws std::runtime_error naming what could not be read; std::invalid_argument for a
///   negative or non-finite limit.
Rig MakeCellRig(const std::string& part, const ArmLimits& arm = {});

/// How the pipeline perceives a pile (docs/perception.md).
enum class Perception {
  kCloud,  ///< Euclidean clusters of the cloud, poses judged by their segment alone (the paper's)
  kFrame,  ///< the depth frame segmented by its pixel grid, poses ranked by the whole frame
};
inline constexpr core::EnumNames<Perception, 2> kPerceptionNames{
    {{{Perception::kFrame, "frame"}, {Perception::kCloud, "cloud"}}}};
/// "cloud" or "frame".
std::string_view PerceptionName(Perception perception);
/// The perception named `name` ("cloud" or "frame"); nullopt for any other name.
std::optional<Perception> ParsePerception(std::string_view name);

/// The perception `collect`, `pick`, `experiment`, `demo` and the GUI's Run panel use unless
/// told otherwise.
inline constexpr Perception kDefaultPerception = Perception::kFrame;

/// Reads the part and its grasp database and builds the cell and the pipeline (the arm's
/// limits `arm`): everything that can fail on bad input, before
/// any store is touched. With `cell` a grpc:// URL, the cell is the remote one there
/// (docs/robot-cell.md), its part type that cell's, and `part` and `arm` are not used. With
/// `estimator` (another rig's of the same part and perception: PickingPipeline::shared_estimator)
/// the pipeline shares it instead of building its own.
/// @throws std::runtime_error naming what could not be read or reached; std::invalid_argument
///   for a negative or non-finite limit, or a bad cell URL.
Rig MakeRig(const std::string& part, Perception perception, const ArmLimits& arm = {},
            const std::string& cell = "",
            std::shared_ptr<const core::PoseEstimator> estimator = nullptr);

/// Sets the rig's part row (added once per store, with its grasp database), gripper row and
/// cell row (the cell's description).
void AddToStore(Rig& rig, storage::Store& store);

/// What a run counts to its end.
enum class RunCount {
  kTrials,  ///< trials made, executed or not
  kPicks,   ///< executed picks
  kBins,    ///< bins picked until they ended (PickMode::clear)
};

/// What a run did, for its summary.
struct Tally {
  int trials = 0, executed = 0, nothing = 0, skipped = 0;
  int successes = 0;         ///< by the simulator's judgement (a real cell's: its own verdict)
  int sensed_successes = 0;  ///< labelled success by the cell's outcome sensor
  int labels_wrong = 0;      ///< picks whose sensed label differs from the judgement
  std::optional<core::OutcomeSensor> sensor;  ///< the simulated sensor that labelled
  std::vector<int64_t> executed_ids;
  core::ConfusionMatrix confusion;  ///< prediction of the executed grasp against the outcome
  std::map<std::string, std::vector<double>> timings;  ///< per stage, per trial [s]
  std::vector<double> candidates, accepted_poses;      ///< per trial
  std::vector<storage::BinRecord> bins;  ///< PickMode::clear: the bins written, in order
  double seconds = 0;                    ///< wall time of the run
  bool interrupted = false;  ///< the cancel token ended the run; a caller with more runs stops
};

/// Writes the trial with its chooser's verdict (the model's prediction of the executed grasp);
/// returns its id. The one write of collect, pick, experiment, demo and the GUI's Run panel.
int64_t StoreTrial(storage::Store& store, const PickTrial& trial);

/// A collection job shared with other collectors, in other processes or on other machines,
/// through the store: its piles are claimed from the store's job table
/// (docs/storage.md#many-writers).
struct JobSpec {
  std::string name;
  int piles = 0;              ///< piles 0 … piles − 1 of the crew's seed
  std::string settings;       ///< JSON of what makes the piles' trials; equal for every collector
  double lease_seconds = 60;  ///< a claim lapses this long after its last renewal [s]
  std::string worker;         ///< this collector's name in the claims (host:pid)
};

/// What a collector did for a job, and where the job stands.
struct JobTally {
  Tally tally;  ///< the trials this collector wrote
  int piles_written = 0;
  int lost_claims = 0;        ///< piles finished after their claim lapsed: not written
  storage::JobStatus status;  ///< the whole job's, at the end
};

/// Adds one written trial (its id `id`) to the tally.
void CountTrial(Tally& t, const PickTrial& trial, int64_t id);

/// The workers of a run and where its pile sequence stands. Piles are the unit of work: pile
/// k of seed S is dropped from SplitMix64(S + k) and picked by one worker, on its own rig; the
/// calling thread is the one writer and stores trials in pile order. What a run stores
/// therefore depends on the seed only, never on the number of workers.
class PickCrew {
 public:
  /// `workers` rigs as MakeRig builds them (in parallel); a remote `cell` is one cell, so
  /// one worker.
  /// @throws std::invalid_argument if workers < 1, or > 1 with a remote cell; as MakeRig.
  PickCrew(const std::string& part, Perception perception, int workers, const ArmLimits& arm = {},
           const std::string& cell = "");
  ~PickCrew();
  PickCrew(const PickCrew&) = delete;
  PickCrew& operator=(const PickCrew&) = delete;

  int workers() const { return static_cast<int>(rigs_.size()); }
  /// The first worker's rig (with the store's part and gripper ids after Begin).
  Rig& rig() { return *rigs_.front(); }
  /// Adds the part and gripper rows to `store` (AddToStore) and starts the pile sequence of
  /// `seed` at its first pile.
  void Begin(storage::Store& store, uint64_t seed);
  /// In lockstep a trial begins only once the one before is written and the run wants another,
  /// so the cell makes no pick that is not stored, and after Ctrl-C the trial being made is
  /// still written. A remote cell is always picked in lockstep; `collect --record` turns it on
  /// for a recording to hold exactly the trials stored. Off, workers run up to 4 piles ahead of
  /// the writer and what they made beyond the run's end is dropped.
  void set_lockstep(bool on) { lockstep_ = on; }
  bool lockstep() const { return lockstep_; }
  /// Runs trials into the store given to Begin until `n` trials were made, `n` picks were
  /// executed or `n` bins ended (`count`), or 20 n + 20 trials (counting trials or picks: a
  /// pile the pipeline cannot read ends the run). Each call starts on the pile after the last
  /// one it wrote a trial of; trials of a pile after the n-th pick are not written (in
  /// lockstep, not made). With mode.clear each pile is a bin: a bin row (Store::AddBin) at its
  /// first trial, its trials pointing at it, its end and figures written when it ends (a run
  /// ended within a bin: `interrupted`). `control`'s token ends the run after the trial being
  /// written (the trials written so far are complete, nothing lost; the tally says
  /// `interrupted`), and its progress hears (trials, picks or bins, n, tally) after each trial
  /// on the calling thread. `on_trial`, when given, sees each trial and its id on the calling
  /// thread. @throws std::logic_error before Begin; std::invalid_argument for kBins without
  /// mode.clear; what a worker threw.
  Tally Run(const PickMode& mode, int n, RunCount count, const RunControl& control = {},
            const std::function<void(const PickTrial&, int64_t)>& on_trial = {});
  /// Picks piles of `job` as the store hands them out, until every pile of the job is done
  /// (waiting for claims of other collectors to end or lapse) or Ctrl-C. Each pile is written
  /// whole, in one transaction that also marks it done, and only while this collector's claim
  /// holds: a collector killed at any moment loses only its piles in progress, which others
  /// pick again once their claims lapse. Claims are renewed while their piles run and given
  /// back when `control`'s token is set. Pile k's trials are those `Run` makes of pile k of the
  /// same seed. `control`'s progress hears (piles written, piles of the job, tally).
  /// @throws std::logic_error before Begin; std::invalid_argument when the store holds the job
  ///   with other settings; what a worker threw.
  JobTally RunJob(const PickMode& mode, const JobSpec& job, const RunControl& control = {});

 private:
  std::vector<std::unique_ptr<Rig>> rigs_;
  std::vector<std::unique_ptr<PickTrialRunner>> runners_;
  storage::Store* store_ = nullptr;
  int next_pile_ = 0;
  bool lockstep_ = false;
};

/// Lines ending in a newline: the counts, the success rate by the simulator's judgement with its
/// interval, the time and the trials an hour; when a sensor other than `truth` labelled, its
/// labels and how many differ from the judgement; the median sizes and stage times.
std::string TallyText(const Tally& t, const std::string& what);

}  // namespace binpick::app
