// The Trials panel: the browser's filters, order and table of trials.
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "app/gui/internal.h"
#include "app/workflows/text.h"

namespace binpick::app::internal {

namespace {

const char* kPredictedNames[] = {"any", "success", "failure"};
const char* kOrderNames[] = {"oldest first (id)",   "newest first (id)",    "review queue",
                             "newest first (date)", "most uncertain first", "by bin"};

// The browser's filters by the executed pick's result and first cause, by the model that chose
// the grasp, and (in a store of several parts) by part; true when one changed `f`.
bool PickAndModelCombos(Workbench& wb, RowFilter& f) {
  bool changed = false;
  {
    // the executed picks' result and first cause
    std::string current = f.result ? std::string(core::PickResultName(*f.result)) : "any";
    if (ImGui::BeginCombo("result", current.c_str())) {
      if (ImGui::Selectable("any", !f.result)) f.result.reset(), changed = true;
      for (const auto r : core::AllPickResults())
        if (ImGui::Selectable(core::PickResultName(r).data(), f.result == r))
          f.result = r, changed = true;
      ImGui::EndCombo();
    }
    ImGui::SameLine();
    current = f.cause ? std::string(core::PickCauseName(*f.cause)) : "any";
    if (ImGui::BeginCombo("cause", current.c_str())) {
      if (ImGui::Selectable("any", !f.cause)) f.cause.reset(), changed = true;
      for (const auto c : core::AllPickCauses())
        if (ImGui::Selectable(core::PickCauseName(c).data(), f.cause == c))
          f.cause = c, changed = true;
      ImGui::EndCombo();
    }
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("the first cause of an executed pick (docs/failures.md)");
  }
  // the model that chose the grasp, and the parts when the store holds trials of more than one
  {
    auto model_name = [](const storage::ModelRecord& m) {
      return "model " + std::to_string(m.id) + " (" + std::string(core::ModelKindName(m.kind)) +
             ")";
    };
    std::string current = !f.chosen_by        ? "any"
                          : *f.chosen_by == 0 ? "none (training)"
                                              : "model " + std::to_string(*f.chosen_by);
    if (ImGui::BeginCombo("chosen by", current.c_str())) {
      if (ImGui::Selectable("any", !f.chosen_by)) f.chosen_by.reset(), changed = true;
      if (ImGui::Selectable("none (training)", f.chosen_by == 0)) f.chosen_by = 0, changed = true;
      for (const auto& m : wb.models())
        if (ImGui::Selectable(model_name(m).c_str(), f.chosen_by == m.id))
          f.chosen_by = m.id, changed = true;
      ImGui::EndCombo();
    }
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip(
          "the model whose prediction chose the grasp (pick); none: training mode or imported");
  }
  std::vector<int64_t> parts;
  for (const auto& r : wb.rows())
    if (r.part_id && std::find(parts.begin(), parts.end(), *r.part_id) == parts.end())
      parts.push_back(*r.part_id);
  if (parts.size() > 1) {
    ImGui::SameLine();
    std::string current = f.part_id ? "part " + std::to_string(*f.part_id) : "any part";
    if (ImGui::BeginCombo("part", current.c_str())) {
      if (ImGui::Selectable("any part", !f.part_id)) f.part_id.reset(), changed = true;
      for (const int64_t p : parts)
        if (ImGui::Selectable(("part " + std::to_string(p)).c_str(), f.part_id == p))
          f.part_id = p, changed = true;
      ImGui::EndCombo();
    }
  }
  return changed;
}

// The browser's table of the visible trials, the selection kept in view.
void TrialTable(Workbench& wb, ViewState& v) {
  const ImGuiTableFlags flags = ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY |
                                ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_SizingStretchProp;
  if (ImGui::BeginTable("trials", 7, flags)) {
    ImGui::TableSetupScrollFreeze(0, 1);
    ImGui::TableSetupColumn("id");
    ImGui::TableSetupColumn("result");
    ImGui::TableSetupColumn("outcome");
    ImGui::TableSetupColumn("label");
    ImGui::TableSetupColumn("SVM");
    ImGui::TableSetupColumn("RF");
    ImGui::TableSetupColumn("review");
    ImGui::TableHeadersRow();
    ImGuiListClipper clipper;
    const auto& visible = wb.visible();
    clipper.Begin(static_cast<int>(visible.size()));
    // keep the selection in view when it moved by keys
    int selected_pos = -1;
    std::optional<int64_t>& scrolled_to = v.scrolled_to;
    if (wb.selected() && scrolled_to != wb.selected()) {
      for (size_t k = 0; k < visible.size(); ++k)
        if (wb.rows()[visible[k]].id == *wb.selected()) selected_pos = static_cast<int>(k);
      scrolled_to = wb.selected();
      if (selected_pos >= 0) clipper.ForceDisplayRangeByIndices(selected_pos, selected_pos + 1);
    }
    while (clipper.Step()) {
      for (int k = clipper.DisplayStart; k < clipper.DisplayEnd; ++k) {
        const TrialRow& r = wb.rows()[visible[static_cast<size_t>(k)]];
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        char id[32];
        std::snprintf(id, sizeof id, "%lld", static_cast<long long>(r.id));
        if (ImGui::Selectable(id, wb.selected() == r.id, ImGuiSelectableFlags_SpanAllColumns))
          wb.Select(r.id);
        if (ImGui::IsItemHovered()) {
          std::string by = r.chosen_by ? "chosen by model " + std::to_string(*r.chosen_by)
                                       : "chosen by no model";
          if (r.bin)
            by += ", bin " + std::to_string(*r.bin) + " pick " + std::to_string(r.bin_pick + 1);
          ImGui::SetTooltip("trial %s, %s, %s", id, r.created_at.c_str(), by.c_str());
        }
        if (k == selected_pos) ImGui::SetScrollHereY(0.5f);
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(r.result ? core::PickResultName(*r.result).data() : "-");
        if (r.result && ImGui::IsItemHovered())
          ImGui::SetTooltip("first cause: %s", core::PickCauseName(r.cause).data());
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(storage::OutcomeName(r.outcome).data());
        ImGui::TableNextColumn();
        ImGui::TextColored(LabelColor(r.label), "%s", storage::LabelName(r.label).data());
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(PredictionText(r.svm).c_str());
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(PredictionText(r.rf).c_str());
        ImGui::TableNextColumn();
        ImGui::Text("%.2f", r.review_priority);
      }
    }
    ImGui::EndTable();
  }
}

// A combo of "any" and the names of an enum's table (core::EnumNames); true when `value`
// changed.
template <typename E, std::size_t N>
bool EnumCombo(const char* label, std::optional<E>& value, const core::EnumNames<E, N>& names) {
  bool changed = false;
  const std::string current = value ? std::string(names.Name(*value)) : "any";
  if (ImGui::BeginCombo(label, current.c_str())) {
    if (ImGui::Selectable("any", !value)) value.reset(), changed = true;
    for (const auto& [e, name] : names.entries) {
      if (ImGui::Selectable(std::string(name).c_str(), value == e)) value = e, changed = true;
    }
    ImGui::EndCombo();
  }
  return changed;
}

// The selected trial's bin: which pick it was, how the bin ended, and a button to show that
// bin alone, its picks in order.
void BinLine(Workbench& wb) {
  const TrialRow* row = wb.selected() ? wb.Row(*wb.selected()) : nullptr;
  if (row == nullptr || !row->bin) return;
  const storage::BinRecord* bin = wb.Bin(*row->bin);
  if (bin == nullptr) return;
  ImGui::Text("bin %lld, pick %d of %d: %d of %s parts out", static_cast<long long>(bin->id),
              row->bin_pick + 1, bin->trials, bin->successes,
              bin->parts ? std::to_string(*bin->parts).c_str() : "?");
  if (ImGui::IsItemHovered()) {
    ImGui::SetTooltip(
        "%s left in the bin, %s of them seen; %d failed grasps excluded; %.1f s of "
        "cell time",
        bin->parts_left ? std::to_string(*bin->parts_left).c_str() : "?",
        bin->parts_visible ? std::to_string(*bin->parts_visible).c_str() : "?", bin->exclusions,
        bin->cell_seconds);
  }
  if (wb.filter().bin != bin->id) {
    ImGui::SameLine();
    if (ImGui::SmallButton("only this bin")) {
      RowFilter f;
      f.bin = bin->id;
      wb.SetFilter(f);
      wb.SetOrder(RowOrder::kBin);
    }
  }
  ImGui::TextDisabled(
      "the bin ended %s",
      bin->end ? std::string(core::kBinEndNames.Name(*bin->end)).c_str() : "(still being picked)");
}

}  // namespace

void BrowserPanel(Workbench& wb, ViewState& v) {
  RowFilter f = wb.filter();
  int predicted = f.predicted_success ? (*f.predicted_success ? 1 : 2) : 0;
  bool changed = false;
  // two filters a line, each a field and its name; the fields share what the names leave
  const ImGuiStyle& style = ImGui::GetStyle();
  const float names = ImGui::CalcTextSize("predicted").x + ImGui::CalcTextSize("chosen by").x;
  const float field = std::clamp((ImGui::GetContentRegionAvail().x - names -
                                  3 * style.ItemInnerSpacing.x - style.ItemSpacing.x) /
                                     2,
                                 60.0f, 140.0f);
  ImGui::PushItemWidth(field);
  changed |= EnumCombo("label", f.label, storage::kLabelNames);
  ImGui::SameLine();
  changed |= EnumCombo("outcome", f.outcome, storage::kOutcomeNames);
  changed |= ImGui::Combo("predicted", &predicted, kPredictedNames, 3);
  ImGui::SameLine();
  changed |= EnumCombo("source", f.source, storage::kSourceNames);
  changed |= PickAndModelCombos(wb, f);
  // the days the trials were made: applied when a field is left after an edit
  ImGui::InputTextWithHint("##from", "from", v.from_day.data(), v.from_day.size(),
                           ImGuiInputTextFlags_CharsDecimal);
  const bool from_done = ImGui::IsItemDeactivatedAfterEdit();
  ImGui::SameLine(0, style.ItemInnerSpacing.x);
  ImGui::InputTextWithHint("days", "to", v.to_day.data(), v.to_day.size(),
                           ImGuiInputTextFlags_CharsDecimal);
  const bool to_done = ImGui::IsItemDeactivatedAfterEdit();
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("made on or after / on or before these days, YYYY-MM-DD (UTC); empty: open");
  if (from_done || to_done) {
    f.from_date = v.from_day.data();
    f.to_date = v.to_day.data();
    changed = true;
  }
  float min_priority = static_cast<float>(f.min_priority);
  if (ImGui::SliderFloat("review >=", &min_priority, 0.0f, 3.0f, "%.2f")) {
    f.min_priority = min_priority;
    changed = true;
  }
  ImGui::SameLine();
  float min_uncertainty = static_cast<float>(f.min_uncertainty);
  if (ImGui::SliderFloat("unsure >=", &min_uncertainty, 0.0f, 1.0f, "%.2f")) {
    f.min_uncertainty = min_uncertainty;
    changed = true;
  }
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip(
        "the models' uncertainty: the forest's 1 - |2p - 1|, else the SVM's exp(-|score|)");
  int order = static_cast<int>(wb.order());
  if (ImGui::Combo("order", &order, kOrderNames, 6)) wb.SetOrder(static_cast<RowOrder>(order));
  ImGui::SameLine();
  if (ImGui::InputInt("go to id", &v.jump_to, 0, 0, ImGuiInputTextFlags_EnterReturnsTrue)) {
    v.status = wb.Select(v.jump_to) ? "trial " + std::to_string(v.jump_to)
                                    : "no trial " + std::to_string(v.jump_to);
  }
  ImGui::PopItemWidth();
  if (changed) {
    f.predicted_success = predicted == 0 ? std::nullopt : std::optional(predicted == 1);
    try {
      wb.SetFilter(f);  // label, outcome, prediction, source, part, model, days, review priority
    } catch (const std::invalid_argument& e) {
      v.status = e.what();  // a bad day: the filter stays as it was
    }
  }
  ImGui::Text("%zu of %zu trials", wb.visible().size(), wb.rows().size());
  if (f.trials || f.bin) {
    // a cell clicked in the failure breakdown or a confusion matrix, or one bin
    ImGui::SameLine();
    if (ImGui::SmallButton("show all")) wb.SetFilter({});
    if (f.trials) ImGui::TextDisabled("only %s", wb.filter().trials_what.c_str());
  }
  BinLine(wb);
  TrialTable(wb, v);
}

}  // namespace binpick::app::internal
