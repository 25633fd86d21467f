#pragma once
/// @file
/// What the snapshot, report and GUI commands share: a store's trials as scenes and pictures.
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "core/evaluation.h"
#include "render/charts.h"
#include "render/headless_ui.h"
#include "render/trial_scene.h"
#include "storage/store.h"

namespace binpick::app {

/// The constant inputs of trial scenes from one store (part meshes and grippers read once).
class TrialAssetCache {
 public:
  explicit TrialAssetCache(const storage::Store& store);
  /// The trial's part mesh (from the store), gripper (the store's, else the default), the
  /// store's feature layout, and the bin of the trial's stored cell (for simulated trials of
  /// stores that kept no cell, the default simulated cell's).
  /// @throws std::runtime_error if the stored mesh does not parse.
  render::TrialAssets For(const storage::TrialRecord& trial);

 private:
  const storage::Store& store_;
  std::map<int64_t, std::shared_ptr<const core::TriangleMesh>> meshes_;
  std::map<int64_t, core::GripperModel> grippers_;
  std::vector<core::Box> bin_;                           // the default simulated cell's
  std::map<int64_t, std::vector<core::Box>> cell_bins_;  // of the stored cells, by id
};

/// How a snapshot looks.
struct SnapshotOptions {
  render::ViewPreset view = render::ViewPreset::kFront;
  int width = 1024, height = 768;
  render::TrialSceneOptions scene;
  bool overlay = true;  ///< the caption (trial, outcome, features, predictions) and legend
};

/// A trial loaded with its cloud and built into a scene, ready to draw from any view.
/// What render draws of a stored trial: its segments, poses, candidates and executed grasp.
render::TrialView TrialViewOf(const storage::TrialRecord& trial);

struct PreparedTrial {
  storage::TrialRecord trial;  ///< without sensor data
  render::TrialScene scene;
};
/// Loads trial `trial_id` and builds its scene.
/// @throws std::invalid_argument for an unknown trial id; std::runtime_error for damaged data.
PreparedTrial PrepareTrial(storage::Store& store, TrialAssetCache& assets, int64_t trial_id,
                           const render::TrialSceneOptions& options);
/// The prepared trial drawn from `options.view` at options' size, with the overlay when
/// asked (options.scene is not used: the scene is built).
render::Image DrawTrial(render::HeadlessUi& ui, const PreparedTrial& prepared,
                        const SnapshotOptions& options);
/// PrepareTrial then DrawTrial.
render::Image TrialSnapshot(render::HeadlessUi& ui, storage::Store& store, TrialAssetCache& assets,
                            int64_t trial_id, const SnapshotOptions& options);

/// A model's cross-validated precision (y, %) against the share of picks it lets through
/// (x, %), one point a threshold, with its operating point `at` marked (report and GUI).
render::LineChart PrecisionRateChart(const std::string& title,
                                     const std::vector<core::OperatingPoint>& curve,
                                     const std::optional<core::OperatingPoint>& at);

/// Draws, inside a HeadlessUi frame, the renderer's `texture` (width × height px, rows bottom
/// up) over the whole frame and `caption` in a dark box at its top left.
void DrawCaptionedImage(unsigned texture, float width, float height, const std::string& caption);

/// Creates the headless UI. @throws std::runtime_error with EGL's reason.
std::unique_ptr<render::HeadlessUi> MakeHeadlessUi();

}  // namespace binpick::app
