#pragma once
/// @file
/// The workbench window drawn with Dear ImGui: trial browser, 3D view, trial panel (features,
/// predictions, histogram, SVM plane, candidates, label history), relabelling, help. A function
/// of the Workbench and a ViewState; the same code draws in a GLFW window and headless.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/gui/workbench.h"
#include "app/report/replay_frames.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/cell_run.h"
#include "app/workflows/failure_analysis.h"
#include "app/workflows/learning.h"
#include "app/workflows/stores.h"
#include "app/workflows/suspects.h"
#include "app/workflows/training.h"
#include "render/camera.h"
#include "render/charts.h"
#include "render/renderer.h"

namespace binpick::app {

/// The Retrain panel: a model trained on the current labels on a worker thread, shown beside
/// the current one, then kept (stored with its provenance) or discarded.
struct RetrainJob {
  bool open = false;
  core::ModelKind kind = core::ModelKind::kRandomForest;
  TrainingParams params;
  int folds = 5;
  std::optional<PreparedTraining> prepared;  ///< the training set read when it started
  std::future<TrainedModel> future;          ///< valid while training
  /// Models trained so far and in all (the final one and one per fold), set by the worker.
  struct Progress {
    std::atomic<int> done{0}, total{1};
  };
  std::shared_ptr<Progress> progress;
  std::chrono::steady_clock::time_point started;
  std::optional<TrainedModel> result;  ///< trained, waiting for keep or discard
  /// The operating point chosen on result->curve (an index), kept with the model; −1: the
  /// learner's default threshold.
  int point = -1;
  std::string message;
  bool running() const { return future.valid(); }
};
/// Starts training `job.kind` on the workbench's current labels; an error value for an
/// unusable training set or when a training is already running or waiting.
core::Result<core::Unit> StartRetrain(Workbench& wb, RetrainJob& job);
/// Moves a finished training into job.result; true when there is one (waits when `block`).
bool PollRetrain(RetrainJob& job, bool block);
/// Chooses the operating point of the waiting model that lets the most picks through at
/// cross-validated precision >= `target` (at least kMinOperatingPointSupport picks predicted
/// to succeed); an error value when there is no waiting model or no point reaches it.
core::Result<core::Unit> ChooseOperatingPoint(RetrainJob& job, double target);
/// Stores the trained model (at the chosen operating point, with its predictions) and reloads
/// the workbench; returns its id.
core::Result<int64_t> KeepRetrained(Workbench& wb, RetrainJob& job);
void DiscardRetrained(RetrainJob& job);

/// The Run panel: collect or pick on the simulated cell, or a remote cell, on a worker thread,
/// through the run engine `collect` and `pick` use (RunCellTrials); new trials appear in the
/// browser while it runs. It offers what those commands do: perception, the arm's limits, a
/// fresh pile per trial, workers, any stored model and how it chooses, the cell's URL.
struct RunJob {
  bool open = false;
  CellRunRequest request;
  std::array<char, 256> cell_url{};  ///< the panel's cell field: empty, or a grpc:// URL
  bool discriminator = false;        ///< pick with a model (else collect in training mode)
  /// The model to pick with; empty: the store's newest model, whatever its kind.
  std::optional<int64_t> model;
  std::unique_ptr<CellRunProgress> progress;
  std::thread thread;
  int reloaded_at = 0;  ///< trials seen at the last reload
  std::chrono::steady_clock::time_point last_reload;
  bool running() const { return progress && !progress->done; }
  RunJob();
  RunJob(const RunJob&) = delete;
  RunJob& operator=(const RunJob&) = delete;
  ~RunJob();
};
/// Starts the run on the workbench's store; an error value when one is running, for a bad
/// cell URL, or to pick in a store without the model asked for (or without any model).
core::Result<core::Unit> StartRun(Workbench& wb, RunJob& job);
/// Reloads the workbench when new trials were written (at most once a second unless
/// `force`), and joins a finished run. Returns the run's error, if it ended with one.
std::optional<std::string> PollRun(Workbench& wb, RunJob& job, bool force);

/// The "Why picks failed" panel: the store's failure breakdown and the predicting model's
/// confusion matrix over executed picks; clicking a cell filters the browser to its trials.
struct FailuresView {
  bool open = false;
  std::optional<FailureBreakdown> breakdown;  ///< computed when opened, and after reloads
  size_t computed_for = 0;                    ///< the browser's row count it was computed for
};
/// The breakdown of the workbench's store, computed again when the trial list changed.
const FailureBreakdown& EnsureBreakdown(Workbench& wb, FailuresView& view);
/// Filters the browser to the trials of the breakdown's cell `index` (in the breakdown's
/// order, largest first); an error value for an index out of range.
core::Result<core::Unit> ShowBreakdownCell(Workbench& wb, FailuresView& view, size_t index);
/// Filters the browser to the executed picks that succeeded (or failed) and that the
/// breakdown's model predicted to succeed (or fail): a cell of its confusion matrix. An error
/// value when no model predicted.
core::Result<core::Unit> ShowConfusionCell(Workbench& wb, FailuresView& view, bool succeeded,
                                           bool predicted_success);

/// The Replay panel: the selected simulated pick executed again on a worker thread, then
/// animated in the 3D view (gripper, fingers, parts, the parts touched so far) on a timeline a
/// person scrubs, the contacts' first touches marked on it.
struct ReplayView {
  int64_t trial = 0;                 ///< the trial replayed (0: none)
  std::optional<ReplaySetup> setup;  ///< its cell, once the worker is done
  struct Done {
    ReplaySetup setup;
    RecordedReplay recorded;
  };
  std::future<Done> future;  ///< valid while the worker runs
  std::optional<RecordedReplay> recorded;
  int frame = 0;  ///< shown
  bool playing = false;
  double played = 0;           ///< seconds of cell time played since the last frame
  std::string message;         ///< why the last replay could not be made
  render::Scene scene;         ///< of the shown frame
  int scene_frame = -1;        ///< the frame `scene` shows
  bool camera_fitted = false;  ///< the 3D view's camera was set to frame the pick
  bool running() const { return future.valid(); }
  bool ready() const { return recorded.has_value() && !recorded->frames.empty(); }
};
/// Replays the selected trial (LoadReplay here, the cell's work on a worker thread); an error
/// value for a trial that cannot be replayed (ReplayTrial's reasons) or while one runs.
core::Result<core::Unit> StartReplayView(Workbench& wb, ReplayView& view);
/// Takes a finished replay (waits when `block`); true when one is ready.
bool PollReplayView(ReplayView& view, bool block);
/// Shows frame `index` (clamped to the replay's frames); false when no replay is ready.
bool ShowReplayFrame(ReplayView& view, int index);
/// Ends the replay: the 3D view shows the trial again.
void CloseReplayView(ReplayView& view);

/// The review session: the store's suspect queue (RankSuspects, ranked on a worker thread),
/// stepped through trial by trial, each confirmed or corrected (a correction is a relabel with
/// the reviewer and reason, as any), with undo. The GUI, the report and `binpick suspects`
/// rank alike.
struct ReviewView {
  bool open = false;
  SuspectOptions options;
  int size = 0;  ///< trials of the queue to review; 0: the first tenth (at least one)
  std::future<SuspectQueue> future;
  std::optional<SuspectQueue> queue;
  /// The verdict of each reviewed position, in queue order: true corrected, false confirmed.
  std::vector<bool> corrected;
  std::string message;
  bool running() const { return future.valid(); }
  /// The trials under review: `size` of the queue, or its first tenth.
  int length() const;
  /// The queue position under review now (the next without a verdict); length() when done.
  size_t position() const { return corrected.size(); }
};
/// Ranks the workbench's store (read here, the folds' models on a worker thread); an error
/// value, naming the counts, for a store the queue cannot rank, or while one ranks.
core::Result<core::Unit> StartReview(Workbench& wb, ReviewView& review);
/// Takes a finished ranking (waits when `block`) and selects the first trial under review;
/// true when a queue is ready.
bool PollReview(Workbench& wb, ReviewView& review, bool block);
/// The verdict on the trial under review: `label` is its label as the reviewer sees it. The
/// same label confirms; another corrects it (Workbench::Relabel with `reason`). Selects the
/// next trial. An error value without a queue, when every trial is reviewed, or for a relabel
/// the store refused (nothing changes then).
core::Result<core::Unit> ReviewVerdict(Workbench& wb, ReviewView& review, storage::Label label,
                                       const std::string& reason);
/// Steps back to the last reviewed trial and takes its verdict back (a correction is undone
/// in the store); an error value when nothing is reviewed.
core::Result<core::Unit> ReviewUndo(Workbench& wb, ReviewView& review);
/// "12 of 40 reviewed, 9 confirmed, 3 corrected".
std::string ReviewProgress(const ReviewView& review);
/// The suspect under review, or nullptr.
const Suspect* CurrentSuspect(const ReviewView& review);

/// What the window shows besides the workbench's state: camera, layers, open panels.
struct ViewState {
  ReviewView review;
  RetrainJob retrain;
  RunJob run;
  FailuresView failures;
  ReplayView replay;
  render::TrialSceneOptions layers;
  render::ViewPreset preset = render::ViewPreset::kFront;
  render::OrbitCamera camera;
  bool show_help = false;
  bool show_candidates = true;
  bool show_history = true;
  /// the Trial panel's poses section: opened or closed on the next frame (the script's `panel
  /// poses on|off`), then the user's to toggle
  std::optional<bool> open_poses;
  std::string status;                         ///< the last action's message (bottom line)
  std::string reason;                         ///< the reason typed for the next relabel
  int jump_to = 0;                            ///< the browser's "go to id" field
  std::array<char, 11> from_day{}, to_day{};  ///< the browser's day fields (YYYY-MM-DD)
  std::optional<int64_t> scrolled_to;         ///< the selection the browser last scrolled to
  // the 3D scene of the selected trial, rebuilt when the trial or the layers change
  std::optional<PreparedTrial> prepared;
  int64_t prepared_for = 0;
  render::TrialSceneOptions prepared_layers;
  bool camera_fitted = false;
  // the SVM plane's points, loaded once on demand (at most plane_limit trials)
  std::optional<std::vector<render::PlanePoint>> plane;
  int plane_total = 0;
  int plane_limit = 600;
  // per-trial and per-model facts read from the store once, not every frame
  int64_t history_for = 0;
  int history_version = -1;
  std::vector<storage::LabelChange> history;
  std::optional<int64_t> line_for_model;
  std::optional<std::array<double, 3>> svm_line;
  // the 3D view is drawn again only when its camera, scene or size changed: a software
  // renderer needs ~70 ms for 100,000 points, a still view costs nothing. Frames while the
  // camera moves are drawn with DrawOptions::Interactive(), then once in full when it stops.
  struct Drawn {
    uint64_t revision = 0;
    int width = 0, height = 0;
    render::OrbitCamera camera;
    bool full = true;  ///< drawn with every point and multisampling
    unsigned texture = 0;
  } drawn;
  int redraws = 0;  ///< 3D redraws so far (for tests and the frame benchmark)
  /// The window's way: after the camera stops (or a new trial), the full picture is drawn over
  /// several frames (Renderer::DrawInSteps, kPointsPerStep points a frame) while the cheap one
  /// shows, so that no frame waits for the whole cloud. Off (headless snapshots, reports): the
  /// full picture is drawn at once.
  bool draw_in_steps = false;
  static constexpr int kPointsPerStep = 4000;
  bool screenshot_requested = false;  ///< P: the window saves its next frame
};

/// Draws one frame of the workbench on the current ImGui frame (display size from ImGui's IO)
/// and handles its keys and mouse. `renderer` draws the 3D view.
void DrawWorkbench(Workbench& wb, ViewState& view, render::Renderer& renderer,
                   TrialAssetCache& assets);

/// Sets the camera to `preset` for the prepared trial (R resets to the current preset).
void ResetCamera(ViewState& view, double aspect);
/// Frames the chosen grasp (F over the 3D view); false when the trial executed no grasp.
bool FocusGrasp(ViewState& view, double aspect);

/// Runs one line of a headless script (docs/gui.md): select N, next, prev, label
/// success|failure|unlabelled [reason...], undo, redo, filter [label=L] [outcome=O]
/// [predicted=P] [source=S] [part=ID] [model=ID|none] [from=YYYY-MM-DD] [to=YYYY-MM-DD]
/// [priority=X] [uncertainty=X] [result=R] [cause=C], order id|newest|review|date|uncertainty, view
/// top|front|grasp, layer NAME on|off, panel help|candidates|history|retrain|run|failures on|off,
/// replay (the selected trial, waiting for it), frame N, replay off,
/// breakdown N (show the trials of the breakdown's cell N, from 0), confusion
/// success|failure success|failure (the trials of a confusion cell: outcome, prediction),
/// retrain svm|rf [folds], keep, discard, run collect|pick TRIALS SEED [CELL-URL] [model=ID]
/// [perception=cloud|frame] [outcome-sensor=truth|width|width+weight] [workers=N] [fresh-pile]
/// [stop-on-predicted-failure] [choose-by=index|score] [arm-force-limit=N] [collision-stop=N],
/// cancel, wait (for training and runs to end), review [svm|rf|gbt] [N] (rank the suspect queue
/// and review its first N, default a tenth), review success|failure [REASON] (the verdict on
/// the trial under review), review back, review off. Blank lines and # comments do nothing. An
/// error value names the bad line; the state is unchanged then.
core::Result<core::Unit> RunScriptLine(Workbench& wb, ViewState& view, const std::string& line);

}  // namespace binpick::app
