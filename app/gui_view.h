#pragma once
/// @file
/// The workbench window drawn with Dear ImGui: trial browser, 3D view, trial panel (features,
/// predictions, histogram, SVM plane, candidates, label history), relabelling, help. A function
/// of the Workbench and a ViewState; the same code draws in a GLFW window and headless.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "app/render_util.h"
#include "app/workbench.h"
#include "render/camera.h"
#include "render/charts.h"
#include "render/renderer.h"

namespace binpick::app {

/// What the window shows besides the workbench's state: camera, layers, open panels.
struct ViewState {
  render::TrialSceneOptions layers;
  render::ViewPreset preset = render::ViewPreset::kFront;
  render::OrbitCamera camera;
  bool show_help = false;
  bool show_candidates = true;
  bool show_history = true;
  std::string status;  ///< the last action's message (bottom line)
  std::string reason;  ///< the reason typed for the next relabel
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
  // renderer needs ~80 ms for 100,000 points, a still view costs nothing
  struct Drawn {
    uint64_t revision = 0;
    int width = 0, height = 0;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    double distance = 0, yaw = 0, pitch = 0;
    unsigned texture = 0;
  } drawn;
  int redraws = 0;  ///< 3D redraws so far (for tests and the frame benchmark)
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
/// [predicted=P] [source=S] [priority=X], order id|newest|review, view top|front|grasp,
/// layer NAME on|off, panel help|candidates|history on|off. Blank lines and # comments do nothing.
/// An error value names the bad line; the state is unchanged then.
core::Result<core::Unit> RunScriptLine(Workbench& wb, ViewState& view, const std::string& line);

}  // namespace binpick::app
