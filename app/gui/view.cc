#include "app/gui/view.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "app/gui/internal.h"
#include "app/workflows/assets.h"
#include "app/workflows/text.h"
#include "core/linear_svm.h"
#include "core/numbers.h"
#include "render/headless_ui.h"

namespace binpick::app {
namespace internal {

// the 3D view's layer checkboxes, by the name the view and scripts use
const LayerToggle kLayerToggles[8] = {{"volume-points", &render::TrialSceneOptions::volume_points},
                                      {"other-points", &render::TrialSceneOptions::other_points},
                                      {"bin", &render::TrialSceneOptions::bin},
                                      {"poses", &render::TrialSceneOptions::estimated_poses},
                                      {"truth", &render::TrialSceneOptions::true_poses},
                                      {"gripper", &render::TrialSceneOptions::gripper},
                                      {"volumes", &render::TrialSceneOptions::swept_volumes},
                                      {"candidates", &render::TrialSceneOptions::candidates}};
std::optional<double> Number(const std::string& text) { return core::ParseNumber(text); }
std::optional<int64_t> WholeNumber(const std::string& text) { return core::ParseWholeNumber(text); }

void SetStatus(ViewState& v, const core::Result<storage::LabelChange>& r, const std::string& what) {
  if (r) {
    v.status = what + ": trial " + std::to_string(r.value().trial_id) + " is now " +
               std::string(storage::LabelName(r.value().new_label)) + " (version " +
               std::to_string(r.value().version) + ", saved)";
  } else {
    v.status = what + ": " + r.error();
  }
}

std::string Pct(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

ImVec4 LabelColor(storage::Label l) {
  switch (l) {
    case storage::Label::kSuccess:
      return {0.35f, 0.85f, 0.45f, 1};
    case storage::Label::kFailure:
      return {0.95f, 0.40f, 0.35f, 1};
    case storage::Label::kUnlabelled:
      return {0.65f, 0.65f, 0.68f, 1};
  }
  return {1, 1, 1, 1};
}

std::string PredictionText(const std::optional<core::Prediction>& p) {
  if (!p) return "-";
  return std::string(p->success ? "S " : "F ") + Pct(p->score);
}

}  // namespace internal

namespace {

using internal::kLayerToggles;
using internal::LabelColor;
using internal::Pct;
using internal::PredictionText;
using internal::SetStatus;
using internal::TrialPanel;

void EnsureScene(Workbench& wb, ViewState& v, TrialAssetCache& assets, double aspect) {
  const auto id = wb.selected();
  if (!id) {
    v.prepared.reset();
    return;
  }
  const bool layers_changed = v.prepared_layers != v.layers;
  if (v.prepared && v.prepared_for == *id && !layers_changed) return;
  const bool new_trial = !v.prepared || v.prepared_for != *id;
  try {
    v.prepared = PrepareTrial(wb.store(), assets, *id, v.layers);
    v.prepared_for = *id;
    v.prepared_layers = v.layers;
    if (new_trial || !v.camera_fitted) ResetCamera(v, aspect);
  } catch (const std::exception& e) {
    v.prepared.reset();
    v.status = "trial " + std::to_string(*id) + ": " + e.what();
  }
}

void View3D(ViewState& v, render::Renderer& renderer) {
  // view presets and layers
  for (const auto p :
       {render::ViewPreset::kTop, render::ViewPreset::kFront, render::ViewPreset::kGrasp}) {
    if (ImGui::RadioButton(render::ViewPresetName(p).data(), v.preset == p)) {
      v.preset = p;
      v.camera_fitted = false;
    }
    ImGui::SameLine();
  }
  // the cloud: coloured by class or by segment, and either class shown or not; then the
  // other layers on a second line
  bool by_segment = v.layers.coloring == render::CloudColoring::kSegment;
  if (ImGui::Checkbox("by segment", &by_segment))
    v.layers.coloring =
        by_segment ? render::CloudColoring::kSegment : render::CloudColoring::kClass;
  ImGui::SameLine();
  ImGui::Checkbox(by_segment ? "segment points" : "volume points", &v.layers.volume_points);
  ImGui::SameLine();
  ImGui::Checkbox(by_segment ? "unsegmented" : "other points", &v.layers.other_points);
  bool first = true;
  for (const auto& [name, member] : kLayerToggles) {
    if (member == &render::TrialSceneOptions::volume_points ||
        member == &render::TrialSceneOptions::other_points)
      continue;
    if (!first) ImGui::SameLine();
    first = false;
    ImGui::Checkbox(name, &(v.layers.*member));
  }
  const ImVec2 size = ImGui::GetContentRegionAvail();
  const int w = std::max(16, static_cast<int>(size.x)), h = std::max(16, static_cast<int>(size.y));
  if (!v.prepared) {
    ImGui::TextDisabled("select a trial");
    return;
  }
  if (!v.camera_fitted) ResetCamera(v, static_cast<double>(w) / h);
  // a replay, while one is shown, takes the view's place (its camera framing the pick once)
  const render::Scene* replay = internal::ReplayScene(v.replay);
  if (replay && !v.replay.camera_fitted) {
    const render::TrialAssets assets = ReplayAssets(*v.replay.setup);
    v.camera = render::PickCamera(assets, v.replay.setup->config.motion.lift_height,
                                  v.replay.setup->config.motion.transfer_distance,
                                  static_cast<double>(w) / h);
    v.replay.camera_fitted = true;
  }
  auto& last = v.drawn;
  const render::Scene& scene = replay ? *replay : v.prepared->scene.scene;
  const bool new_picture = scene.revision == 0 || last.revision != scene.revision ||
                           last.width != w || last.height != h || last.texture == 0;
  const bool moved = last.camera != v.camera;
  // while the camera moves, a cheaper frame (fewer points, no multisampling); in full again
  // on the first frame it stands still
  // a moving frame is drawn at half size and shown magnified: a quarter of the fill, and its
  // sparser points drawn twice as large
  auto interactive = [&] {
    return renderer.Draw(scene, v.camera, std::max(1, w / 2), std::max(1, h / 2),
                         render::DrawOptions::Interactive());
  };
  if (v.draw_in_steps) {
    // the window: a cheap picture at once, then the full one drawn over the next frames
    if (new_picture || moved) {
      last = {scene.revision, w, h, v.camera, false, interactive()};
      ++v.redraws;
    } else if (!last.full) {
      if (const auto texture =
              renderer.DrawInSteps(scene, v.camera, w, h, ViewState::kPointsPerStep)) {
        last.texture = *texture;
        last.full = true;
        ++v.redraws;
      }
    }
  } else if (new_picture || moved || !last.full) {
    const bool full = new_picture || !moved;
    last = {scene.revision, w,    h,
            v.camera,       full, full ? renderer.Draw(scene, v.camera, w, h) : interactive()};
    ++v.redraws;
  }
  const unsigned tex = last.texture;
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  render::OpaqueImage(tex, static_cast<float>(w), static_cast<float>(h));
  const bool hovered = ImGui::IsItemHovered();
  ImGuiIO& io = ImGui::GetIO();
  if (hovered) {
    const bool shift = io.KeyShift;
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Left) && !shift)
      v.camera.Orbit(io.MouseDelta.x, io.MouseDelta.y);
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Middle) ||
        (ImGui::IsMouseDragging(ImGuiMouseButton_Left) && shift))
      v.camera.Pan(io.MouseDelta.x, io.MouseDelta.y, h);
    if (io.MouseWheel != 0) {
      const auto [o, d] = v.camera.Ray(io.MousePos.x - origin.x, io.MousePos.y - origin.y, w, h);
      v.camera.Zoom(io.MouseWheel, o + v.camera.distance * d);
    }
    if (!io.WantTextInput && ImGui::IsKeyPressed('R')) {
      ResetCamera(v, static_cast<double>(w) / h);
      v.status = "view reset";
    }
    if (!io.WantTextInput && ImGui::IsKeyPressed('F'))
      v.status = FocusGrasp(v, static_cast<double>(w) / h) ? "focused on the chosen grasp"
                                                           : "this trial executed no grasp";
  }
  // legend in the corner
  ImDrawList* dl = ImGui::GetWindowDrawList();
  float y = origin.y + 6;
  for (const auto& e : replay ? render::PickLegend() : render::TrialLegend(v.layers)) {
    dl->AddRectFilled(ImVec2(origin.x + 6, y + 3), ImVec2(origin.x + 16, y + 13),
                      ImGui::ColorConvertFloat4ToU32(ImVec4(e.color.r, e.color.g, e.color.b, 1)));
    dl->AddText(ImVec2(origin.x + 22, y), IM_COL32(230, 230, 230, 220), e.name.c_str());
    y += ImGui::GetFontSize();
  }
}

void Help(ViewState& v) {
  if (!v.show_help) return;
  ImGui::SetNextWindowPos(
      ImVec2(ImGui::GetIO().DisplaySize.x / 2, ImGui::GetIO().DisplaySize.y / 2), ImGuiCond_Always,
      ImVec2(0.5f, 0.5f));
  ImGui::Begin("Keys (H closes)", &v.show_help,
               ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoCollapse);
  const char* keys[][2] = {
      {"S / F / U", "label the trial success / failure / unlabelled (saved at once)"},
      {"Ctrl+Z, Ctrl+Shift+Z", "undo, redo the session's label changes"},
      {"J or Right, K or Left", "next, previous trial in the filtered list"},
      {"left drag", "orbit the 3D view"},
      {"middle drag, Shift+left drag", "pan"},
      {"wheel", "zoom toward the cursor"},
      {"R (over the 3D view)", "reset the view"},
      {"F (over the 3D view)", "focus the chosen grasp (elsewhere F labels failure)"},
      {"P", "save a screenshot (PNG in the working folder)"},
      {"H", "this help"}};
  if (ImGui::BeginTable("keys", 2, ImGuiTableFlags_RowBg)) {
    for (const auto& k : keys) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(k[0]);
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(k[1]);
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

}  // namespace

void ResetCamera(ViewState& v, double aspect) {
  if (!v.prepared) return;
  v.camera = render::TrialCamera(v.prepared->scene, v.preset, aspect);
  v.camera_fitted = true;
}

bool FocusGrasp(ViewState& v, double aspect) {
  if (!v.prepared || !v.prepared->scene.grasp_region) return false;
  v.camera = render::TrialCamera(v.prepared->scene, render::ViewPreset::kGrasp, aspect);
  v.camera_fitted = true;
  return true;
}

void DrawWorkbench(Workbench& wb, ViewState& v, render::Renderer& renderer,
                   TrialAssetCache& assets) {
  ImGuiIO& io = ImGui::GetIO();
  const float W = io.DisplaySize.x, H = io.DisplaySize.y;
  const float status_h = ImGui::GetFrameHeight() + 6;
  const float left = std::max(300.0f, W * 0.26f), right = std::max(320.0f, W * 0.28f);
  const ImGuiWindowFlags fixed =
      ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
      ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoBackground;
  // keys, unless a text field has them
  if (!io.WantTextInput) {
    const bool ctrl = io.KeyCtrl, shift = io.KeyShift;
    // F and R over the 3D view are handled there
    // under review, S and F give the verdict on the queue's trial and Ctrl+Z takes it back
    const bool reviewing = v.review.open && CurrentSuspect(v.review) != nullptr;
    auto verdict = [&](storage::Label label) {
      if (auto done = ReviewVerdict(wb, v.review, label, v.reason); !done)
        v.review.message = done.error();
    };
    if (ctrl && ImGui::IsKeyPressed('Z')) {
      if (v.review.open && !shift && !v.review.corrected.empty()) {
        if (auto back = ReviewUndo(wb, v.review); !back) v.review.message = back.error();
      } else {
        SetStatus(v, shift ? wb.Redo() : wb.Undo(), shift ? "redo" : "undo");
      }
    }
    if (!ctrl && ImGui::IsKeyPressed('S')) {
      if (reviewing) {
        verdict(storage::Label::kSuccess);
      } else {
        SetStatus(v, wb.Relabel(storage::Label::kSuccess, v.reason), "relabel");
      }
    }
    if (reviewing && !ctrl && ImGui::IsKeyPressed('F')) verdict(storage::Label::kFailure);
    if (!ctrl && ImGui::IsKeyPressed('U'))
      SetStatus(v, wb.Relabel(storage::Label::kUnlabelled, v.reason), "relabel");
    if (ImGui::IsKeyPressed('J') || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_RightArrow)))
      wb.Next();
    if (ImGui::IsKeyPressed('K') || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_LeftArrow)))
      wb.Previous();
    if (ImGui::IsKeyPressed('H')) v.show_help = !v.show_help;
    if (ImGui::IsKeyPressed('P')) v.screenshot_requested = true;
  }
  const float center_w = W - left - right;
  EnsureScene(wb, v, assets, std::max(1.0f, center_w) / std::max(1.0f, H - status_h));

  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(ImVec2(left, H - status_h));
  ImGui::Begin("Trials", nullptr, fixed);
  internal::BrowserPanel(wb, v);
  ImGui::End();

  ImGui::SetNextWindowPos(ImVec2(left, 0));
  ImGui::SetNextWindowSize(ImVec2(center_w, H - status_h));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(4, 4));
  ImGui::Begin("3D view", nullptr, fixed);
  View3D(v, renderer);
  // F over the view focuses; anywhere else it labels failure
  if (!io.WantTextInput && !io.KeyCtrl && ImGui::IsKeyPressed('F') &&
      !ImGui::IsWindowHovered(ImGuiHoveredFlags_ChildWindows) &&
      !(v.review.open && CurrentSuspect(v.review) != nullptr))
    SetStatus(v, wb.Relabel(storage::Label::kFailure, v.reason), "relabel");
  ImGui::End();
  ImGui::PopStyleVar();

  ImGui::SetNextWindowPos(ImVec2(W - right, 0));
  ImGui::SetNextWindowSize(ImVec2(right, H - status_h));
  ImGui::Begin("Trial", nullptr, fixed);
  TrialPanel(wb, v);
  ImGui::End();

  ImGui::SetNextWindowPos(ImVec2(0, H - status_h));
  ImGui::SetNextWindowSize(ImVec2(W, status_h));
  ImGui::Begin("status", nullptr,
               fixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoScrollbar);
  if (ImGui::SmallButton("Retrain")) v.retrain.open = !v.retrain.open;
  ImGui::SameLine();
  if (ImGui::SmallButton(v.run.running() ? "Run (running)" : "Run")) v.run.open = !v.run.open;
  ImGui::SameLine();
  if (ImGui::SmallButton("Failures")) v.failures.open = !v.failures.open;
  ImGui::SameLine();
  if (ImGui::SmallButton("Review")) v.review.open = !v.review.open;
  ImGui::SameLine();
  ImGui::TextUnformatted(v.status.empty() ? "H: keys" : v.status.c_str());
  ImGui::SameLine(W - 330);
  ImGui::TextDisabled("%s  |  undo %s  redo %s", wb.store_name().c_str(),
                      wb.CanUndo() ? "yes" : "no", wb.CanRedo() ? "yes" : "no");
  ImGui::End();
  PollRetrain(v.retrain, false);
  PollReview(wb, v.review, false);
  if (const auto error = PollRun(wb, v.run, false)) v.status = "the run stopped: " + *error;
  internal::RetrainPanel(wb, v);
  internal::RunPanel(wb, v);
  internal::ReviewPanel(wb, v);
  internal::FailuresWindow(wb, v);
  // another trial selected: its own view again, not the old replay
  if ((v.replay.ready() || !v.replay.message.empty()) && wb.selected() != v.replay.trial) {
    CloseReplayView(v.replay);
    v.camera_fitted = false;
  }
  internal::ReplayWindow(wb, v);
  Help(v);
}

}  // namespace binpick::app
