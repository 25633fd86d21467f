#pragma once
/// @file
/// What the workbench window's translation units share (view.cc, script.cc and the panels).
/// Internal to the GUI.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <imgui.h>

#include "app/gui/view.h"

namespace binpick::app::internal {

/// A 3D-view layer checkbox, by the name the view and scripts use.
using LayerToggle = std::pair<const char*, bool render::TrialSceneOptions::*>;
extern const LayerToggle kLayerToggles[8];

/// The whole text as a number, or empty (core::ParseNumber, core::ParseWholeNumber).
std::optional<double> Number(const std::string& text);
std::optional<int64_t> WholeNumber(const std::string& text);

/// The status line after a label change (or its error).
void SetStatus(ViewState& v, const core::Result<storage::LabelChange>& r, const std::string& what);

/// A score with three decimals.
std::string Pct(double v);
/// A label's colour in tables and the trial panel.
ImVec4 LabelColor(storage::Label l);
/// "S 0.812", "F 0.120", or "-" without a prediction.
std::string PredictionText(const std::optional<core::Prediction>& p);

/// The Trials panel: filters, order and the table of trials.
void BrowserPanel(Workbench& wb, ViewState& v);
/// The Retrain panel, when open.
void RetrainPanel(Workbench& wb, ViewState& v);
/// The Run panel, when open.
void RunPanel(Workbench& wb, ViewState& v);
/// The Review suspects panel, when open.
void ReviewPanel(Workbench& wb, ViewState& v);

/// The selected trial's panel: what it is, relabel, its features, histogram and SVM plane,
/// label history, estimated poses with their gates, and candidates.
void TrialPanel(Workbench& wb, ViewState& v);

/// The "Why picks failed" window, when open.
void FailuresWindow(Workbench& wb, ViewState& v);

/// The Replay window, while a replay is made or shown.
void ReplayWindow(Workbench& wb, ViewState& v);
/// The scene of the replay's shown frame, rebuilt when the frame changed; null without one.
const render::Scene* ReplayScene(ReplayView& view);

}  // namespace binpick::app::internal
