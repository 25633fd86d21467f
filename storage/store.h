#pragma once
/// @file
/// The trial store: one SQLite file of picking trials, labels with their full history, and
/// models with their provenance (schema and queries in docs/storage.md). No SQLite type appears
/// here. A Store is used from one thread; several processes may open the same file (WAL: one
/// writer, any number of readers).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/bin_clearing.h"
#include "core/camera.h"
#include "core/discriminator.h"
#include "core/enum_names.h"
#include "core/features.h"
#include "core/grasp_selection.h"
#include "core/outcome_sensor.h"
#include "core/pick_analysis.h"
#include "core/result.h"
#include "core/segment.h"

namespace binpick::storage {

/// The schema version this binpick writes (PRAGMA user_version).
inline constexpr int kSchemaVersion = 13;

/// A trial's label: what the trial is taken to be for training. Kept apart from the outcome.
enum class Label { kUnlabelled, kSuccess, kFailure };
/// What the cell reported.
enum class Outcome { kUnknown, kSuccess, kFailure };
/// Where a trial came from: the simulated cell, a real cell, an imported file, or the
/// rule-labelled synthetic scenes (a stand-in, docs/learning.md).
enum class TrialSource { kSimulated, kReal, kImported, kSynthetic };

/// The names of labels, outcomes and sources (core::EnumNames), as the store, the command
/// line and the GUI write them.
inline constexpr core::EnumNames<Label, 3> kLabelNames{{{{Label::kSuccess, "success"},
                                                         {Label::kFailure, "failure"},
                                                         {Label::kUnlabelled, "unlabelled"}}}};
inline constexpr core::EnumNames<Outcome, 3> kOutcomeNames{{{{Outcome::kSuccess, "success"},
                                                             {Outcome::kFailure, "failure"},
                                                             {Outcome::kUnknown, "unknown"}}}};
inline constexpr core::EnumNames<TrialSource, 4> kSourceNames{
    {{{TrialSource::kSimulated, "simulated"},
      {TrialSource::kReal, "real"},
      {TrialSource::kImported, "imported"},
      {TrialSource::kSynthetic, "synthetic"}}}};
std::string_view LabelName(Label l);         ///< "success", "failure", "unlabelled"
std::string_view OutcomeName(Outcome o);     ///< "success", "failure", "unknown"
std::string_view SourceName(TrialSource s);  ///< "simulated", "real", "imported", "synthetic"
std::optional<Label> ParseLabel(std::string_view s);
std::optional<Outcome> ParseOutcome(std::string_view s);
std::optional<TrialSource> ParseSource(std::string_view s);
/// The label an outcome implies: success → success, failure → failure, unknown → unlabelled.
Label LabelOf(Outcome o);

/// A part pose estimated in a trial, with its estimation error and the truth where known.
struct PartPoseRecord {
  std::optional<int64_t> part_id;
  core::Pose X_WO = core::Pose::Identity();
  double error = 0;                       ///< the estimator's error norm [m]
  std::optional<core::Pose> X_WO_true;    ///< ground truth (simulated cell)
  std::optional<int> segment;             ///< the segment it was estimated from
  bool accepted = true;                   ///< passed the error gate: candidates are made from it
  std::optional<double> inlier_fraction;  ///< of the segment's points within 3 mm of the model
  /// schema 8: of the model's pixels at X_WO, the fraction the camera saw through
  std::optional<double> violations;
  std::optional<double> outside;  ///< schema 8: how far the model reaches out of the bin [m]
  /// schema 8: the gates the estimate failed (core::FailedPoseGates: "error", "violations",
  /// "outside", "ambiguous", "claimed", "inliers"); empty when accepted, nullopt for a pose
  /// stored before the gates were kept
  std::optional<std::vector<std::string>> rejected_by;
};

/// How a trial chose its grasp.
enum class TrialMode { kTraining, kDiscriminator };
/// Whether a trial's grasp was executed.
enum class TrialStatus {
  kExecuted,
  kSkipped,        ///< the best candidate was predicted to fail (pick --stop-on-predicted-failure)
  kNothingToPick,  ///< no accepted pose, or no candidate was reachable
};
inline constexpr core::EnumNames<TrialMode, 2> kTrialModeNames{
    {{{TrialMode::kTraining, "training"}, {TrialMode::kDiscriminator, "discriminator"}}}};
inline constexpr core::EnumNames<TrialStatus, 3> kTrialStatusNames{
    {{{TrialStatus::kExecuted, "executed"},
      {TrialStatus::kSkipped, "skipped"},
      {TrialStatus::kNothingToPick, "nothing-to-pick"}}}};
std::string_view TrialModeName(TrialMode m);      ///< "training", "discriminator"
std::string_view TrialStatusName(TrialStatus s);  ///< "executed", "skipped", "nothing-to-pick"
std::optional<TrialMode> ParseTrialMode(std::string_view s);
std::optional<TrialStatus> ParseTrialStatus(std::string_view s);

/// One grasp candidate of a trial and what selection made of it.
struct CandidateRecord {
  int object = 0;  ///< index into the trial's poses
  int grasp = 0;   ///< index into the part's grasp database
  core::Grasp grasp_W;
  double stability = 0;
  int subset = 0;
  bool reachable = false;
  core::CandidateFate fate = core::CandidateFate::kLaterSubset;
  std::optional<core::SweptVolumeFeatures> features;
  std::optional<int64_t> model_id;  ///< the model that predicted, if any
  std::optional<core::Prediction> prediction;
  std::vector<double> joints;  ///< the arm's joint angles at the grasp [rad], when IK solved
};

/// A finger touching a part other than the target.
struct ContactRecord {
  int finger = 1;                    ///< +1 or −1 (core::Finger), 0 for the palm
  int part_index = 0;                ///< index into the trial's poses, −1 for a part without one
  std::string phase;                 ///< "approach", "closing", "lift" or "transfer"
  double time = 0;                   ///< since the approach started [s]
  std::optional<double> peak_force;  ///< largest normal force over the phase [N]
  std::optional<double> part_moved;  ///< the touched part's move, first touch to phase end [m]
  std::optional<int> cell_part;      ///< the cell's index of the touched part (simulation)
};

/// What the cell measured of an executed pick beyond its success, and the first cause named
/// from it (core::NameFirstCause; docs/failures.md). Real and imported trials carry what their
/// cell or meta file gives; the rest stays empty and the cause is unknown.
struct PickRecord {
  std::optional<core::PickResult> result;  ///< empty: the cell did not say
  core::PickCause cause = core::PickCause::kUnknown;
  std::string cause_text;                     ///< the cause in words, for a person
  std::optional<double> target_push;          ///< the target's move during the approach [m]
  std::optional<double> slip;                 ///< the target's slip in the hand, closing to end [m]
  std::optional<double> slip_angle;           ///< … and its turn [rad]
  std::optional<core::PickPhase> lost_phase;  ///< when a dropped target was found lost
  std::optional<double> lost_slip;            ///< its slip before that [m]
  /// The largest external force on the hand over the pick [N] (core::PickOutcome).
  std::optional<double> hand_force;
  std::optional<core::PickPhase> stop_phase;  ///< where the arm's collision stop tripped
  /// How far short of the grasp the hand stalled on the approach [m] (core::PickOutcome).
  std::optional<double> approach_shortfall;
  std::optional<int> held_part;    ///< pose index of the part held instead of the target
  std::optional<int> target_part;  ///< the cell's index of the target (simulation, replay)
  std::string cell_digest;         ///< SHA-256 of the cell's description (simulation, replay)
};

/// What the cell's outcome sensor read of an executed pick (schema 10;
/// docs/robot-cell.md#the-outcome-sensor): the readings its label came from.
struct SensorRecord {
  /// The simulated sensor that labelled the pick; empty for a real cell's own verdict and for
  /// trials stored before schema 10.
  std::optional<core::OutcomeSensor> sensor;
  core::SensorReadings readings;  ///< with the sensors' noise
  /// The deciding reading's distance from its threshold in standard deviations, positive on
  /// the success side (core::SensedOutcome::margin); empty when no reading decided.
  std::optional<double> margin;
};

/// A stored prediction of a trial's executed grasp by a model.
struct PredictionRecord {
  int64_t model_id = 0;
  core::Prediction prediction;
};

/// Everything the store keeps of one trial.
struct TrialRecord {
  int64_t id = 0;          ///< set by the store
  std::string created_at;  ///< ISO 8601 UTC; set by the store when empty
  TrialSource source = TrialSource::kImported;
  std::string source_detail;     ///< e.g. the imported file's name
  std::optional<uint64_t> seed;  ///< the simulated cell's seed
  std::optional<int64_t> part_id;
  std::optional<int64_t> gripper_id;
  /// The cell the trial was made on (Store::AddCell); empty for imported trials and trials of
  /// stores older than schema 9.
  std::optional<int64_t> cell_id;
  std::optional<core::DepthImage> depth;  ///< sensor data: a depth image, and/or
  std::vector<Eigen::Vector3f> cloud;     ///< a cloud (imported clouds) [m, world]
  /// the pipeline's clustering; each segment's indices increasing, into the cloud (the depth
  /// image's valid pixels in row order)
  std::vector<core::Segment> segments;
  std::vector<PartPoseRecord> poses;
  std::vector<CandidateRecord> candidates;
  std::optional<int> chosen_candidate;
  /// Stored exactly (schema 4): a loaded grasp is the executed one bit for bit.
  std::optional<core::Grasp> executed_grasp;
  std::optional<core::SweptVolumeFeatures> features;  ///< of the executed grasp
  /// What the cell reported: for a simulated trial, what its outcome sensor sensed (`sensed`).
  Outcome outcome = Outcome::kUnknown;
  /// The simulator's judgement of an executed pick (schema 10; simulated trials stored before
  /// it: their outcome, which was judged by the simulator). Evaluation may read it where asked;
  /// no command trains on it.
  std::optional<Outcome> true_outcome;
  SensorRecord sensed;  ///< of an executed grasp
  std::vector<ContactRecord> contacts;
  PickRecord pick;                   ///< of an executed grasp
  Label label = Label::kUnlabelled;  ///< at ingest; later changes go through Relabel
  int label_version = 0;             ///< set by the store
  std::optional<TrialMode> mode;     ///< of the picking pipeline's trials
  std::optional<int64_t> model_id;   ///< the discriminator that chose, if any
  TrialStatus status = TrialStatus::kExecuted;
  std::optional<uint64_t> pile_seed;  ///< the simulated pile this trial picked from
  std::optional<int> pile_pick;       ///< 0 for a pile's first pick, then 1, 2, …
  /// The bin this trial picked from (Store::AddBin; schema 11), with pile_pick its index in
  /// the bin; empty for trials not of a bin picked until it ended.
  std::optional<int64_t> bin_id;
  /// Stage times of the decision and the pick, in order ("segment", "pose", …) [s].
  std::vector<std::pair<std::string, double>> timings;
  std::vector<PredictionRecord> predictions;  ///< loaded; stored with AddPredictions
};

/// One row of a trial listing (LoadTrial has the rest).
struct TrialSummary {
  int64_t id = 0;
  std::string created_at;  ///< ISO 8601 UTC, as TrialRecord::created_at
  TrialSource source = TrialSource::kImported;
  std::optional<int64_t> part_id;
  Outcome outcome = Outcome::kUnknown;
  Label label = Label::kUnlabelled;
  bool has_features = false;
  /// The model whose prediction chose the grasp (discriminator-mode trials); empty otherwise.
  std::optional<int64_t> chosen_by;
  std::optional<core::Prediction> prediction;         ///< by the filter's model (or the newest)
  std::optional<core::PickResult> result;             ///< of an executed pick, when known
  core::PickCause cause = core::PickCause::kUnknown;  ///< kUnknown also when not executed
};

/// An executed pick as failure breakdowns read it: one query, no sensor data.
struct PickSummary {
  int64_t id = 0;
  TrialSource source = TrialSource::kImported;
  std::string source_detail;
  std::optional<int64_t> part_id;
  /// How the pick ended: the simulator's judgement where it judged (TrialRecord::true_outcome),
  /// else what the cell reported. Breakdowns and baselines are of what happened.
  Outcome outcome = Outcome::kUnknown;
  Outcome reported = Outcome::kUnknown;  ///< what the cell reported (TrialRecord::outcome)
  std::optional<TrialMode> mode;
  std::optional<core::PickResult> result;
  core::PickCause cause = core::PickCause::kUnknown;
  std::string cause_text;
  std::optional<core::Pose> X_WO;       ///< the chosen target's estimated pose [W]
  std::optional<core::Pose> X_WO_true;  ///< and its truth, where known [W]
};

/// Filters of ListTrials; empty fields do not filter.
struct TrialFilter {
  std::optional<Label> label;
  std::optional<Outcome> outcome;
  std::optional<TrialSource> source;
  std::optional<bool> predicted_success;   ///< needs a model: `model_id` or the newest one
  std::optional<int64_t> model_id;         ///< whose predictions to report (default newest)
  std::optional<core::PickResult> result;  ///< executed picks of this result kind
  std::optional<core::PickCause> cause;    ///< executed picks of this first cause
  bool with_predictions = true;            ///< false: leave TrialSummary::prediction empty (faster)
};

/// One entry of a trial's label history. Undo appends an entry; nothing is ever deleted.
struct LabelChange {
  int64_t id = 0;
  int64_t trial_id = 0;
  int version = 0;                 ///< the trial's label_version after this change (0 = ingest)
  std::optional<Label> old_label;  ///< empty for the ingest entry
  Label new_label = Label::kUnlabelled;
  std::string changed_by;
  std::string changed_at;
  std::string reason;
  std::optional<int64_t> undoes;     ///< the change this entry undid
  std::optional<int64_t> undone_by;  ///< the entry that undid this one
  std::optional<int64_t> redoes;     ///< the undo entry this one reverted
};

/// A trained model with its provenance.
struct ModelRecord {
  int64_t id = 0;
  core::ModelKind kind = core::ModelKind::kLinearSvm;
  std::string created_at;
  std::string params_json;      ///< hyper-parameters and seed
  std::string training_digest;  ///< SHA-256 of the training set (docs/storage.md)
  int training_size = 0;
  std::string cv_json;         ///< cross-validation metrics
  std::vector<uint8_t> bytes;  ///< the model in the binpick model format
  std::string notes;
};

/// One trial of a training set: the label version used.
struct TrainingItem {
  int64_t trial_id = 0;
  int label_version = 0;
  Label label = Label::kUnlabelled;
};

/// The SHA-256 (hex) of a training set: of the lines "trial_id label_version label\n" in
/// trial order. Equal sets give equal digests; any relabel changes it.
std::string TrainingSetDigest(std::vector<TrainingItem> items);
/// The SHA-256 of `bytes` in hex (64 characters).
std::string Sha256Hex(std::string_view bytes);

/// A collection job's piles by state (Store::StartJob, ClaimPile, CompletePile).
struct JobStatus {
  int piles = 0;
  int pending = 0;
  int claimed = 0;
  int done = 0;
  int64_t trials = 0;  ///< written by the piles that are done
  int reclaimed = 0;   ///< piles claimed more than once (their first worker died or stopped)
};

/// What ClaimPile found.
struct PileClaim {
  enum class Kind {
    kClaimed,  ///< `pile` is this worker's now
    kWait,     ///< none is free, but others hold claims that may lapse: ask again later
    kDone,     ///< every pile of the job is done
  };
  Kind kind = Kind::kDone;
  int pile = -1;
};

/// A bin picked until it ended (`binpick clear`; schema 11): where it came from, what was
/// done with it and what was left.
struct BinRecord {
  int64_t id = 0;                     ///< set by the store
  std::string created_at;             ///< ISO 8601 UTC; set by the store when empty
  std::optional<uint64_t> pile_seed;  ///< the simulated pile's seed
  std::optional<int64_t> part_id;
  std::optional<int64_t> cell_id;  ///< Store::AddCell's row
  TrialMode mode = TrialMode::kTraining;
  std::optional<int64_t> model_id;  ///< the discriminator that chose, in discriminator mode
  std::optional<int> parts;         ///< in the bin at its first capture, where the cell knows
  int trials = 0;                   ///< trials of the bin, executed or not
  int picks = 0;                    ///< executed picks
  int successes = 0;                ///< by the simulator's judgement (a real cell: its own verdict)
  int exclusions = 0;               ///< failed grasps excluded on a pile they left as it was
  std::optional<int> parts_left;    ///< in the bin at the end, where the cell knows
  std::optional<int> parts_visible;  ///< of them, seen by the last capture (docs/robot-cell.md)
  std::optional<core::BinEnd> end;   ///< empty while the bin is being picked
  double cell_seconds = 0;           ///< the bin's picks in cell time (docs/robot-cell.md) [s]
};

/// A trial of a bin (Store::BinPicks).
struct BinPick {
  int64_t trial = 0;
  int64_t bin = 0;
  int pick = 0;  ///< 0 for the bin's first trial
};

/// What Store::CopyFrom wrote: each table's name and rows, in the order copied.
struct CopyReport {
  std::vector<std::pair<std::string, int64_t>> rows;
};

/// True when `location` names a store on a server (`postgresql://…`, `postgres://…`) rather
/// than a file.
bool IsStoreUrl(std::string_view location);

/// `text` (a store's location, or a message naming one) as it may be shown or logged: the
/// password of every `postgresql://` URL in it replaced by `***`.
std::string ShownLocation(std::string_view text);

/// An open trial store: a SQLite file (the embedded default) or a PostgreSQL database
/// (`postgresql://user@host:port/db`, any libpq connection URI), with the same tables and the
/// same semantics. Open reports a store it cannot use (missing, not SQLite, another program's
/// database, a newer schema, a server it cannot reach) as a value; operations on an open store
/// report expected failures (unknown ids, nothing to undo, a relabel conflict) as values, bad
/// records by std::invalid_argument, and database failures (disk full, a lost connection) by
/// std::runtime_error, with no partial trial written. One thread uses a Store at a time; many
/// processes may use one store at once.
class Store {
 public:
  /// How Open treats a missing file or an empty database.
  enum class Mode { kOpenExisting, kCreate };

  /// Opens (and with kCreate creates) a store, migrating an older schema forward. `path` is a
  /// file or a `postgresql://` URL (IsStoreUrl).
  /// Errors (as values): missing file, not a SQLite database, corrupt, a schema newer than
  /// kSchemaVersion, a database that is not a binpick store, a server that refuses or is down.
  /// An error names the store with its password masked.
  static core::Result<std::unique_ptr<Store>> Open(const std::filesystem::path& path, Mode mode);
  ~Store();

  /// Where the store is, as it may be shown: the file, or the URL with its password masked.
  const std::filesystem::path& path() const;
  /// Where the store is, as given to Open (a URL with its credentials): to open it again, in
  /// another process or thread; never to show.
  const std::string& location() const;
  /// The histogram layout every trial's features use (set at creation).
  core::FeatureLayout layout() const;

  // parts, grippers, grasp databases
  /// Adds a part (`mesh_format` "stl" or "ply", `units` of the mesh's coordinates); returns its
  /// id. @throws std::invalid_argument for an empty name or mesh, another format, or a name in use.
  int64_t AddPart(const std::string& name, const std::string& mesh_format,
                  std::span<const uint8_t> mesh, const std::string& units = "m");
  /// The id of the part named `name`, adding it with its grasp database first when the store has
  /// none of that name. One transaction: of processes that add the same part at once, one adds it
  /// and the others get its id, with the grasp database already in place.
  /// `model_json`: the part file's JSON (core::PartModelToJson), kept with the part (and set
  /// on a part of that name that has none) so that what reads the store later needs no part
  /// file; empty: none.
  int64_t EnsurePart(const std::string& name, const std::string& mesh_format,
                     std::span<const uint8_t> mesh, const std::vector<core::GraspRecord>& grasps,
                     const std::string& units = "m", const std::string& model_json = "");
  /// The part file's JSON kept with the part; nullopt for a part without (stores older than
  /// schema 12, parts added by AddPart) or an unknown id.
  std::optional<std::string> PartModelJson(int64_t part_id) const;
  std::optional<int64_t> FindPart(const std::string& name) const;
  /// Every part's id and name, by id.
  std::vector<std::pair<int64_t, std::string>> Parts() const;
  /// The part's name; nullopt for an unknown id.
  std::optional<std::string> PartName(int64_t part_id) const;
  /// The part's mesh bytes and format; nullopt for an unknown id.
  std::optional<std::pair<std::string, std::vector<uint8_t>>> PartMesh(int64_t part_id) const;
  int64_t AddGripper(const core::GripperModel& gripper);
  std::optional<core::GripperModel> LoadGripper(int64_t gripper_id) const;
  /// Adds the description of a cell trials are made on (core::CellInfo, kept as
  /// CellInfoToJson's text); returns its id. @throws std::invalid_argument for a bad bin,
  ///   camera or gripper.
  int64_t AddCell(const core::CellInfo& cell);
  /// The cell's description; empty for an unknown id.
  std::optional<core::CellInfo> LoadCell(int64_t cell_id) const;
  /// Replaces the part's grasp database, while no trial refers to the part: a trial's packed
  /// candidates are read through it (docs/storage.md#candidates).
  /// @throws std::invalid_argument for an unknown part or one that trials refer to.
  void SetGraspDatabase(int64_t part_id, const std::vector<core::GraspRecord>& grasps);
  std::vector<core::GraspRecord> LoadGraspDatabase(int64_t part_id) const;

  // trials
  /// Writes the whole trial in one transaction and returns its id.
  /// @throws std::invalid_argument for inconsistent records (features of another layout,
  ///   a chosen candidate out of range, an unknown part or gripper id, an invalid depth image).
  int64_t AddTrial(const TrialRecord& trial);
  /// Writes many trials in one transaction (all or none) and returns their ids.
  /// @throws std::invalid_argument as AddTrial; then nothing is written.
  std::vector<int64_t> AddTrials(const std::vector<TrialRecord>& trials);
  /// The trial, or nullopt for an unknown id. Without `sensor_data` the depth image and cloud
  /// are left empty (fast).
  std::optional<TrialRecord> LoadTrial(int64_t id, bool sensor_data = true) const;
  /// The trial's cloud in the world frame (back-projected from its depth image, or decoded);
  /// an error for an unknown id or damaged sensor data.
  core::Result<std::vector<Eigen::Vector3f>> LoadCloud(int64_t id) const;
  /// Trials in id order. @throws std::invalid_argument when predicted_success is asked and
  ///   there is no model.
  std::vector<TrialSummary> ListTrials(const TrialFilter& filter = {}) const;
  int64_t TrialCount() const;
  /// The ids of the trials picked from the simulated pile of `pile_seed`, in id order.
  std::vector<int64_t> PileTrials(uint64_t pile_seed) const;
  /// The ids of the trials of `status`, in id order.
  std::vector<int64_t> TrialsWithStatus(TrialStatus status) const;
  /// Every executed trial, in id order, with its result, cause and the chosen target's pose.
  std::vector<PickSummary> ListPicks() const;
  /// The outcome sensor's record of every executed trial with the opening its grasp planned
  /// (Grasp::grasp_opening), by trial id; trials stored before schema 10 have an empty record.
  std::map<int64_t, std::pair<SensorRecord, std::optional<double>>> SensorRecords() const;
  /// The simulator's judgement of every executed trial that has one (TrialRecord::true_outcome),
  /// by trial id. For evaluation where asked; nothing trains on it.
  std::map<int64_t, Outcome> TrueOutcomes() const;
  /// SQLite's integrity check plus binpick's own: every trial has as many poses, candidates and
  /// contacts as it declares. An error lists the problems.
  core::Result<core::Unit> CheckIntegrity() const;

  // labels
  /// Sets the label (a no-op change is still recorded), or an error for an unknown trial.
  /// With `if_version`, only if the trial's label is still at that version (the version the
  /// caller showed its user): otherwise a conflict error that names the current label and
  /// version, and nothing is written. Writers relabelling one trial at once take turns, so no
  /// change is lost either way.
  core::Result<LabelChange> Relabel(int64_t trial_id, Label label, const std::string& by,
                                    const std::string& reason,
                                    std::optional<int> if_version = std::nullopt);
  /// Undoes the trial's newest change that is not undone yet (ingest excepted): the label
  /// goes back, and an entry recording the undo is appended. Error when nothing is left.
  core::Result<LabelChange> Undo(int64_t trial_id, const std::string& by);
  /// Re-applies the change undone most recently, as an editor's redo: possible after undos
  /// until the next Relabel. Error when there is nothing to redo.
  core::Result<LabelChange> Redo(int64_t trial_id, const std::string& by);
  /// Every entry, oldest first; empty for an unknown trial.
  std::vector<LabelChange> History(int64_t trial_id) const;

  // models
  /// Stores a model with its exact training set (in one transaction) and returns its id.
  int64_t AddModel(const ModelRecord& model, const std::vector<TrainingItem>& training_set);
  std::vector<ModelRecord> ListModels(bool with_bytes = false) const;
  std::optional<ModelRecord> LoadModel(int64_t id) const;
  std::vector<TrainingItem> TrainingSet(int64_t model_id) const;
  /// The model's stored predictions of trials' executed grasps, in trial id order (empty for
  /// an unknown model).
  std::vector<std::pair<int64_t, core::Prediction>> Predictions(int64_t model_id) const;
  /// Stores (or replaces) predictions of trials' executed grasps by a model.
  void AddPredictions(int64_t model_id,
                      const std::vector<std::pair<int64_t, core::Prediction>>& predictions);

  // collection jobs shared by many collectors (docs/storage.md#many-writers)
  /// Registers job `name` of `piles` piles (0 … piles − 1) made with `settings` (JSON of what
  /// makes a pile's trials), or finds it registered with the same: many collectors start one
  /// job. An error (as a value) when a job of that name has other settings or another number
  /// of piles, naming both. @throws std::invalid_argument for an empty name or piles < 1.
  core::Result<JobStatus> StartJob(const std::string& name, const std::string& settings, int piles);
  /// The job's piles by state; nullopt for an unknown job.
  std::optional<JobStatus> Job(const std::string& name) const;
  /// Claims for `worker` the lowest pile of the job that is pending or whose claim lapsed,
  /// until `lease_seconds` from now (by the database's clock); concurrent claimers never get
  /// the same pile (PostgreSQL: FOR UPDATE SKIP LOCKED; SQLite: one writer at a time).
  PileClaim ClaimPile(const std::string& job, const std::string& worker, double lease_seconds);
  /// Extends every claim `worker` holds in the job to `lease_seconds` from now.
  void RenewClaims(const std::string& job, const std::string& worker, double lease_seconds);
  /// Returns the worker's unfinished claims to pending (a collector stopped by Ctrl-C).
  void ReleaseClaims(const std::string& job, const std::string& worker);
  /// Writes the pile's trials (and their predictions) and marks the pile done, in one
  /// transaction, if `worker` still holds its claim: the ids; nullopt, with nothing written,
  /// when the claim lapsed and another worker took the pile.
  /// @throws std::invalid_argument as AddTrial (then nothing is written).
  std::optional<std::vector<int64_t>> CompletePile(const std::string& job, int pile,
                                                   const std::string& worker,
                                                   const std::vector<TrialRecord>& trials);

  // bins picked until they ended (binpick clear)
  /// Adds a bin; returns its id. @throws std::invalid_argument for an unknown part, cell or model.
  int64_t AddBin(const BinRecord& bin);
  /// Writes the bin's figures and end (by bin.id). @throws std::invalid_argument for an
  /// unknown id.
  void UpdateBin(const BinRecord& bin);
  /// Every bin, in id order.
  std::vector<BinRecord> Bins() const;
  /// The bin's trials, in the order they were picked.
  std::vector<int64_t> BinTrials(int64_t bin_id) const;
  /// Every trial of a bin: (trial, bin, its index in the bin), in trial id order.
  std::vector<BinPick> BinPicks() const;

  // whole stores
  /// Copies every row of `source` (trials with their sensor data, label histories, models with
  /// their training sets and predictions, parts, grippers, grasp databases, the store's
  /// description) into this store, which must be empty, keeping every id; in one transaction,
  /// so an error leaves this store as it was. `progress(table, rows)` is called every 1,000
  /// rows and at each table's end. Errors (as values): this store is not empty, a database
  /// failure.
  core::Result<CopyReport> CopyFrom(
      const Store& source, const std::function<void(std::string_view, int64_t)>& progress = {});
  /// The SHA-256 (hex) of the store's whole content: every table's rows in key order, each
  /// value with its storage class, independent of the back end (a zero's sign does not count,
  /// as SQLite keeps none). Two stores with equal digests
  /// hold the same trials, labels, histories and models.
  std::string ContentDigest() const;
  /// Each table's digest (name, SHA-256 hex), in copy order; ContentDigest is the digest of
  /// these. Where two stores differ, these say in which tables.
  std::vector<std::pair<std::string, std::string>> TableDigests() const;

 private:
  struct Impl;
  explicit Store(std::unique_ptr<Impl> impl);
  // Replaces the part's grasps inside the caller's transaction.
  void WriteGrasps(int64_t part_id, const std::vector<core::GraspRecord>& grasps);
  std::unique_ptr<Impl> impl_;
};

}  // namespace binpick::storage
