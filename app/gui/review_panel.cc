// The Review suspects panel: the queue's trial under review with its evidence (the learner's
// out-of-fold probability, the sensor's reading against its threshold, the width read against
// the width planned, the cell's account), S/F to confirm or correct, back, replay, retrain.
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "app/gui/internal.h"
#include "core/outcome_sensor.h"

namespace binpick::app::internal {

namespace {

// one piece of evidence: its words and its doubt as a bar
void Evidence(const char* what, const std::string& text, double doubt) {
  ImGui::TextUnformatted(what);
  ImGui::SameLine(120);
  ImGui::ProgressBar(static_cast<float>(doubt), ImVec2(90, 0), Pct(doubt).c_str());
  ImGui::SameLine();
  ImGui::TextWrapped("%s", text.c_str());
}

void SuspectEvidence(Workbench& wb, const Suspect& s, const ReviewView& r) {
  char buf[256];
  ImGui::Text("trial %lld, %zu of %d in the queue: labelled", static_cast<long long>(s.trial_id),
              r.position() + 1, r.length());
  ImGui::SameLine();
  const TrialRow* row = wb.Row(s.trial_id);
  const storage::Label label = row ? row->label : s.label;
  ImGui::TextColored(LabelColor(label), "%s", std::string(storage::LabelName(label)).c_str());
  ImGui::Text("suspect score %.3f", s.score);
  std::snprintf(buf, sizeof buf, "%s out of fold: p(success) %.3f",
                std::string(core::ModelKindName(r.options.kind)).c_str(), s.p_success);
  Evidence("model", buf, s.model_doubt);
  const core::SensorReadings& rd = s.sensed.readings;
  if (rd.opening_after_lift && s.sensed.margin) {
    const double threshold =
        *rd.opening_after_lift - *s.sensed.margin * core::OutcomeSensorModel{}.opening_noise;
    std::snprintf(
        buf, sizeof buf, "%s: opened %.1f mm after the lift, threshold %.1f mm (%+.1f sd)",
        s.sensed.sensor ? std::string(core::kOutcomeSensorNames.Name(*s.sensed.sensor)).c_str()
                        : "cell",
        *rd.opening_after_lift * 1000, threshold * 1000, *s.sensed.margin);
  } else {
    std::snprintf(
        buf, sizeof buf, "no reading (%s)",
        s.result == core::PickResult::kBlocked ? "the arm's collision stop" : "none stored");
  }
  Evidence("sensor", buf, s.sensor_doubt);
  if (rd.held_mass) {
    ImGui::SameLine();
    ImGui::Text("weighed %.0f g", *rd.held_mass * 1000);
  }
  if (s.planned_opening && rd.opening_after_lift) {
    std::snprintf(buf, sizeof buf, "read %.1f mm where the grasp planned %.1f mm",
                  *rd.opening_after_lift * 1000, *s.planned_opening * 1000);
  } else {
    std::snprintf(buf, sizeof buf, "no planned width to compare");
  }
  Evidence("width", buf, s.width_doubt);
  std::string contacts;
  if (const storage::TrialRecord* t = wb.SelectedTrial(); t && t->id == s.trial_id)
    contacts = "; " + std::to_string(t->contacts.size()) + " neighbour contact(s)";
  ImGui::Text("cell's account: %s; first cause %s%s",
              s.result ? std::string(core::PickResultName(*s.result)).c_str() : "unknown",
              std::string(core::PickCauseName(s.cause)).c_str(), contacts.c_str());
}

}  // namespace

void ReviewPanel(Workbench& wb, ViewState& v) {
  ReviewView& r = v.review;
  if (!r.open) return;
  ImGui::SetNextWindowSize(ImVec2(640, 0), ImGuiCond_Always);
  ImGui::SetNextWindowPos(
      ImVec2(ImGui::GetIO().DisplaySize.x * 0.5f, ImGui::GetIO().DisplaySize.y - 40),
      ImGuiCond_Always, ImVec2(0.5f, 1));
  ImGui::SetNextWindowBgAlpha(1.0f);
  ImGui::Begin("Review suspects", &r.open,
               ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_AlwaysAutoResize);
  if (r.running()) ImGui::BeginDisabled();
  ImGui::PushItemWidth(80);
  if (ImGui::BeginCombo("learner", std::string(core::ModelKindName(r.options.kind)).c_str())) {
    for (const auto& [kind, name] : core::kModelKindNames.entries) {
      if (ImGui::Selectable(std::string(name).c_str(), kind == r.options.kind))
        r.options.kind = kind;
    }
    ImGui::EndCombo();
  }
  ImGui::SameLine();
  ImGui::InputInt("trials (0: a tenth)", &r.size, 0);
  r.size = std::max(0, r.size);
  ImGui::PopItemWidth();
  ImGui::SameLine();
  if (ImGui::Button(r.queue ? "Rank again" : "Rank")) {
    if (auto started = StartReview(wb, r); !started) r.message = started.error();
  }
  if (r.running()) ImGui::EndDisabled();
  if (!r.queue || r.message != ReviewProgress(r)) ImGui::TextUnformatted(r.message.c_str());
  if (r.queue) {
    const int done = static_cast<int>(r.position());
    ImGui::ProgressBar(r.length() > 0 ? static_cast<float>(done) / r.length() : 0, ImVec2(-1, 0),
                       ReviewProgress(r).c_str());
  }
  if (const Suspect* s = CurrentSuspect(r)) {
    ImGui::Separator();
    SuspectEvidence(wb, *s, r);
    ImGui::Separator();
    if (ImGui::Button("S: success")) {
      if (auto done = ReviewVerdict(wb, r, storage::Label::kSuccess, v.reason); !done)
        r.message = done.error();
    }
    ImGui::SameLine();
    if (ImGui::Button("F: failure")) {
      if (auto done = ReviewVerdict(wb, r, storage::Label::kFailure, v.reason); !done)
        r.message = done.error();
    }
    ImGui::SameLine();
  } else if (r.queue) {
    ImGui::TextUnformatted("every trial of the review is reviewed: retrain to see the effect");
  }
  if (r.queue && !r.corrected.empty() && ImGui::Button("Back (Ctrl+Z)")) {
    if (auto back = ReviewUndo(wb, r); !back) r.message = back.error();
  }
  if (r.queue) ImGui::SameLine();
  if (ImGui::Button("Replay")) {
    if (auto started = StartReplayView(wb, v.replay); !started) v.status = started.error();
  }
  ImGui::SameLine();
  if (ImGui::Button("Retrain")) v.retrain.open = true;
  ImGui::End();
}

}  // namespace binpick::app::internal
