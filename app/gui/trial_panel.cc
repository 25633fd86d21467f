// The workbench window's trial panel: the selected trial, its relabel buttons, features, charts,
// label history, estimated poses and candidates.
#include <imgui.h>

#include <algorithm>
#include <array>
#include <cstdio>

#include "app/gui/internal.h"
#include "app/workflows/assets.h"
#include "app/workflows/text.h"
#include "core/linear_svm.h"
#include "render/charts.h"

namespace binpick::app::internal {
namespace {

void LoadPlane(Workbench& wb, ViewState& v) {
  std::vector<const TrialRow*> labelled;
  for (const auto& r : wb.rows())
    if (r.label != storage::Label::kUnlabelled && r.has_features) labelled.push_back(&r);
  v.plane_total = static_cast<int>(labelled.size());
  std::vector<render::PlanePoint> pts;
  const size_t n = std::min(labelled.size(), static_cast<size_t>(v.plane_limit));
  for (size_t k = 0; k < n; ++k) {
    // evenly spaced through the store when it holds more than the limit
    const TrialRow* r = labelled[k * labelled.size() / std::max<size_t>(n, 1)];
    const auto t = wb.store().LoadTrial(r->id, false);
    if (t && t->features)
      pts.push_back(
          {t->features->sum_h, t->features->sum_d, r->label == storage::Label::kSuccess ? 1 : -1});
  }
  v.plane = std::move(pts);
}

// The trial's grasp candidates: fate, subset, stability and prediction, one row each.
void CandidatesTable(const storage::TrialRecord& t) {
  if (ImGui::BeginTable("candidates", 5, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY,
                        ImVec2(0, 220))) {
    ImGui::TableSetupScrollFreeze(0, 1);
    for (const char* c : {"#", "fate", "subset", "stability", "prediction"})
      ImGui::TableSetupColumn(c);
    ImGui::TableHeadersRow();
    ImGuiListClipper clip;
    clip.Begin(static_cast<int>(t.candidates.size()));
    while (clip.Step())
      for (int i = clip.DisplayStart; i < clip.DisplayEnd; ++i) {
        const auto& c = t.candidates[static_cast<size_t>(i)];
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        ImGui::Text("%d", i);
        ImGui::TableNextColumn();
        const render::Rgba col = render::FateColor(c.fate);
        ImGui::TextColored(ImVec4(col.r, col.g, col.b, 1), "%s",
                           core::CandidateFateName(c.fate).data());
        ImGui::TableNextColumn();
        ImGui::Text("%d", c.subset);
        ImGui::TableNextColumn();
        ImGui::Text("%.3f", c.stability);
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(PredictionText(c.prediction).c_str());
      }
    ImGui::EndTable();
  }
}

}  // namespace

void TrialPanel(Workbench& wb, ViewState& v) {
  const storage::TrialRecord* t = wb.SelectedTrial();
  if (!t) {
    ImGui::TextDisabled("no trial selected (click one, or J / K)");
    return;
  }
  ImGui::Text("trial %lld  %s", static_cast<long long>(t->id), t->created_at.c_str());
  ImGui::Text("%s%s%s, %s", storage::SourceName(t->source).data(), t->mode ? ", " : "",
              t->mode ? storage::TrialModeName(*t->mode).data() : "",
              storage::TrialStatusName(t->status).data());
  ImGui::Text("outcome %s   label ", storage::OutcomeName(t->outcome).data());
  ImGui::SameLine(0, 0);
  ImGui::TextColored(LabelColor(t->label), "%s", storage::LabelName(t->label).data());
  ImGui::SameLine();
  ImGui::TextDisabled("(version %d)", t->label_version);
  if (t->status == storage::TrialStatus::kExecuted) {
    // what the cell saw, and the first cause in words (wrapped: it can be long)
    ImGui::Text("result %s:",
                t->pick.result ? core::PickResultName(*t->pick.result).data() : "unknown");
    ImGui::SameLine();
    ImGui::PushTextWrapPos(0);
    ImGui::TextUnformatted(t->pick.cause_text.c_str());
    const std::string arm =
        ArmText(t->pick.hand_force, t->pick.approach_shortfall, t->pick.stop_phase);
    if (!arm.empty()) ImGui::TextDisabled("%s", arm.c_str());
    ImGui::PopTextWrapPos();
    if (t->source == storage::TrialSource::kSimulated && ImGui::SmallButton("replay the pick")) {
      if (const auto r = StartReplayView(wb, v.replay); !r) v.status = "replay: " + r.error();
    }
  }
  // relabel
  if (ImGui::Button("S success"))
    SetStatus(v, wb.Relabel(storage::Label::kSuccess, v.reason), "relabel");
  ImGui::SameLine();
  if (ImGui::Button("F failure"))
    SetStatus(v, wb.Relabel(storage::Label::kFailure, v.reason), "relabel");
  ImGui::SameLine();
  if (ImGui::Button("U unlabelled"))
    SetStatus(v, wb.Relabel(storage::Label::kUnlabelled, v.reason), "relabel");
  char reason[160];
  std::snprintf(reason, sizeof reason, "%s", v.reason.c_str());
  ImGui::SetNextItemWidth(-1);
  if (ImGui::InputTextWithHint("##reason", "reason for the next relabel (optional)", reason,
                               sizeof reason))
    v.reason = reason;
  t = wb.SelectedTrial();  // a relabel reloads it
  if (!t) return;
  ImGui::Separator();
  if (t->features) {
    ImGui::Text("n %d   sum h %.4f m   sum d %.4f m", t->features->n, t->features->sum_h,
                t->features->sum_d);
    if (v.prepared) ImGui::TextDisabled("%d target points removed", v.prepared->scene.target);
  } else {
    ImGui::TextDisabled("no features (nothing executed)");
  }
  for (const auto& p : t->predictions)
    ImGui::Text("model %lld: %s (score %.3f)", static_cast<long long>(p.model_id),
                p.prediction.success ? "success" : "failure", p.prediction.score);
  const float w = ImGui::GetContentRegionAvail().x;
  if (t->features &&
      ImGui::CollapsingHeader("histogram and SVM plane", ImGuiTreeNodeFlags_DefaultOpen)) {
    const core::FeatureConfig fc = wb.store().layout().Config();
    if (static_cast<int>(t->features->histogram.size()) == fc.histogram_size()) {
      const ImVec2 p = ImGui::GetCursorScreenPos();
      const float hh = std::min(w * 0.85f, 260.0f);
      render::Draw(ImGui::GetWindowDrawList(), {p.x, p.y, w, hh},
                   render::HistogramChart(*t->features, fc, "histogram of (d, h)"));
      ImGui::Dummy(ImVec2(w, hh));
    }
    if (!v.plane) LoadPlane(wb, v);
    render::FeaturePlaneChart plane;
    plane.title = "(sum h, sum d): " + std::to_string(v.plane->size()) + " of " +
                  std::to_string(v.plane_total) + " labelled trials; this one ringed";
    plane.points = *v.plane;
    plane.marked = render::PlanePoint{t->features->sum_h, t->features->sum_d, 0};
    if (v.line_for_model != wb.newest_svm()) {
      v.line_for_model = wb.newest_svm();
      v.svm_line.reset();
      if (wb.newest_svm())
        if (const auto m = wb.store().LoadModel(*wb.newest_svm())) {
          const auto model = core::DeserializeModel(m->bytes);
          if (const auto* svm = dynamic_cast<const core::LinearSvm*>(model.get())) {
            const auto [a, c] = svm->RawHyperplane();
            v.svm_line = std::array<double, 3>{a[0], a[1], c};
          }
        }
    }
    plane.line = v.svm_line;
    const ImVec2 p = ImGui::GetCursorScreenPos();
    const float ph = std::min(w * 0.75f, 260.0f);
    render::Draw(ImGui::GetWindowDrawList(), {p.x, p.y, w, ph}, plane);
    ImGui::Dummy(ImVec2(w, ph));
  }
  if (v.show_history && ImGui::CollapsingHeader("label history", ImGuiTreeNodeFlags_DefaultOpen)) {
    if (v.history_for != t->id || v.history_version != t->label_version ||
        (!v.history.empty() && v.history.size() < static_cast<size_t>(t->label_version) + 1)) {
      v.history = wb.store().History(t->id);
      v.history_for = t->id;
      v.history_version = t->label_version;
    }
    for (const auto& c : v.history) {
      ImGui::Text("v%d %s -> %s  %s  %s%s%s", c.version,
                  c.old_label ? storage::LabelName(*c.old_label).data() : "(ingest)",
                  storage::LabelName(c.new_label).data(), c.changed_by.c_str(),
                  c.changed_at.c_str(), c.reason.empty() ? "" : "  ", c.reason.c_str());
    }
  }
  if (v.open_poses) {
    ImGui::SetNextItemOpen(*v.open_poses);
    v.open_poses.reset();
  }
  if (!t->poses.empty() && ImGui::CollapsingHeader("poses")) {
    // every estimate with what its gates judged: why a part got no candidates
    ImGui::PushTextWrapPos(0);
    for (size_t i = 0; i < t->poses.size(); ++i) {
      const storage::PartPoseRecord& p = t->poses[i];
      const ImVec4 col =
          p.accepted ? ImVec4(0.35f, 0.85f, 0.45f, 1) : ImVec4(0.95f, 0.55f, 0.35f, 1);
      ImGui::TextColored(col, "%zu", i);
      ImGui::SameLine();
      ImGui::TextUnformatted(PoseText(p).c_str());
    }
    ImGui::PopTextWrapPos();
  }
  if (v.show_candidates && ImGui::CollapsingHeader("candidates")) CandidatesTable(*t);
}

}  // namespace binpick::app::internal
