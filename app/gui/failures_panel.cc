// The workbench's "Why picks failed" window: the failure breakdown and the predicting model's
// confusion matrix, each cell a button that filters the browser to its trials.
#include <imgui.h>

#include <algorithm>
#include <cstdio>

#include "app/gui/internal.h"
#include "app/gui/view.h"
#include "render/charts.h"

namespace binpick::app {
namespace {

std::string CellName(const BreakdownCell& c) {
  std::string s = std::string(c.result ? core::PickResultName(*c.result) : "unknown") + " / " +
                  std::string(core::PickCauseName(c.cause)) + " / pose " +
                  std::string(PoseClassName(c.pose));
  if (c.predicted_success) s += " / predicted " + std::string(PredictionName(c.predicted_success));
  return s;
}

// filters the browser to `trials` (any order), every other filter cleared, and selects the
// first of them unless the selection is one
void ShowTrials(Workbench& wb, std::vector<int64_t> trials, const std::string& what) {
  std::sort(trials.begin(), trials.end());
  const bool keep =
      wb.selected() && std::binary_search(trials.begin(), trials.end(), *wb.selected());
  if (!keep && !trials.empty()) wb.Select(trials.front());
  RowFilter f;
  f.trials = std::move(trials);
  f.trials_what = what;
  wb.SetFilter(f);
}

}  // namespace

const FailureBreakdown& EnsureBreakdown(Workbench& wb, FailuresView& view) {
  if (!view.breakdown || view.computed_for != wb.rows().size()) {
    view.breakdown = BreakDownPicks(wb.store(), std::nullopt);
    view.computed_for = wb.rows().size();
  }
  return *view.breakdown;
}

core::Result<core::Unit> ShowBreakdownCell(Workbench& wb, FailuresView& view, size_t index) {
  using R = core::Result<core::Unit>;
  const FailureBreakdown& b = EnsureBreakdown(wb, view);
  if (index >= b.cells.size()) {
    return R::Error("the breakdown has " + std::to_string(b.cells.size()) + " cells, no cell " +
                    std::to_string(index));
  }
  ShowTrials(wb, b.cells[index].trials, CellName(b.cells[index]));
  return R::Ok({});
}

core::Result<core::Unit> ShowConfusionCell(Workbench& wb, FailuresView& view, bool succeeded,
                                           bool predicted_success) {
  using R = core::Result<core::Unit>;
  const FailureBreakdown& b = EnsureBreakdown(wb, view);
  if (!b.model) return R::Error("no model predicted the executed picks");
  std::vector<int64_t> trials;
  for (const PickRow& r : b.picks) {
    if (r.success == succeeded && r.predicted_success == predicted_success)
      trials.push_back(r.trial);
  }
  ShowTrials(wb, trials,
             std::string(succeeded ? "succeeded" : "failed") + ", model " +
                 std::to_string(*b.model) + " predicted " +
                 (predicted_success ? "success" : "failure"));
  return R::Ok({});
}

namespace internal {

void FailuresWindow(Workbench& wb, ViewState& v) {
  if (!v.failures.open) return;
  const FailureBreakdown& b = EnsureBreakdown(wb, v.failures);
  // over the 3D view, clear of the browser it filters
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  ImGui::SetNextWindowPos(ImVec2(std::max(300.0f, display.x * 0.26f) + 8, 60),
                          ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(560, 520), ImGuiCond_FirstUseEver);
  ImGui::Begin("Why picks failed", &v.failures.open, ImGuiWindowFlags_NoCollapse);
  ImGui::Text("%d executed pick(s), %d failure(s)%s", b.executed, b.failures,
              b.model ? (", predictions by model " + std::to_string(*b.model)).c_str() : "");
  // failures by first cause, split by whether the target's pose was right
  if (!b.failures_by_cause.empty()) {
    const render::BarChart chart = FailuresByCauseChart(b);
    const float h = 50.0f + 26.0f * static_cast<float>(chart.labels.size());
    const ImVec2 at = ImGui::GetCursorScreenPos();
    const float w = ImGui::GetContentRegionAvail().x;
    render::Draw(ImGui::GetWindowDrawList(), render::Rect{at.x, at.y, w, h}, chart);
    ImGui::Dummy(ImVec2(w, h));
  }
  // the confusion matrix of the predicting model over executed picks: click a cell
  if (b.model) {
    int n[2][2] = {{0, 0}, {0, 0}};  // [succeeded][predicted success]
    for (const PickRow& r : b.picks)
      if (r.predicted_success) ++n[r.success ? 1 : 0][*r.predicted_success ? 1 : 0];
    ImGui::Text("model %lld on the executed picks (click a cell):",
                static_cast<long long>(*b.model));
    if (ImGui::BeginTable("confusion", 3,
                          ImGuiTableFlags_Borders | ImGuiTableFlags_SizingFixedFit)) {
      ImGui::TableSetupColumn("");
      ImGui::TableSetupColumn("predicted success");
      ImGui::TableSetupColumn("predicted failure");
      ImGui::TableHeadersRow();
      for (const bool succeeded : {true, false}) {
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(succeeded ? "succeeded" : "failed");
        for (const bool predicted : {true, false}) {
          ImGui::TableNextColumn();
          char label[48];
          std::snprintf(label, sizeof label, "%d##c%d%d", n[succeeded][predicted], succeeded,
                        predicted);
          if (ImGui::Selectable(label))
            (void)ShowConfusionCell(wb, v.failures, succeeded, predicted);
        }
      }
      ImGui::EndTable();
    }
  }
  ImGui::TextDisabled("click a row to show its trials in the browser");
  if (ImGui::BeginTable(
          "breakdown", 5,
          ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_BordersInnerV)) {
    ImGui::TableSetupScrollFreeze(0, 1);
    for (const char* c : {"result", "first cause", "pose", "predicted", "picks"})
      ImGui::TableSetupColumn(c);
    ImGui::TableHeadersRow();
    for (size_t k = 0; k < b.cells.size(); ++k) {
      const BreakdownCell& c = b.cells[k];
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      const std::string label =
          std::string(c.result ? core::PickResultName(*c.result) : "unknown") + "##cell" +
          std::to_string(k);
      const bool shown = wb.filter().trials && wb.filter().trials_what == CellName(c);
      if (ImGui::Selectable(label.c_str(), shown, ImGuiSelectableFlags_SpanAllColumns))
        (void)ShowBreakdownCell(wb, v.failures, k);
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(core::PickCauseName(c.cause).data());
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(PoseClassName(c.pose).data());
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(PredictionName(c.predicted_success).data());
      ImGui::TableNextColumn();
      ImGui::Text("%zu", c.trials.size());
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

}  // namespace internal
}  // namespace binpick::app
