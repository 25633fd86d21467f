#include "app/gui_view.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "app/commands.h"
#include "app/gui_internal.h"
#include "core/linear_svm.h"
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
// The whole text as a number, or empty (std::stod alone reads "12abc" as 12).
std::optional<double> Number(const std::string& text) {
  size_t used = 0;
  try {
    const double x = std::stod(text, &used);
    if (used == text.size() && std::isfinite(x)) return x;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}
std::optional<int64_t> WholeNumber(const std::string& text) {
  size_t used = 0;
  try {
    const long long x = std::stoll(text, &used);
    if (used == text.size()) return x;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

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

const char* kLabelNames[] = {"any", "success", "failure", "unlabelled"};
const char* kOutcomeNames[] = {"any", "success", "failure", "unknown"};
const char* kPredictedNames[] = {"any", "success", "failure"};
const char* kSourceNames[] = {"any", "simulated", "real", "imported", "synthetic"};
const char* kOrderNames[] = {"oldest first (id)", "newest first (id)", "review queue",
                             "newest first (date)", "most uncertain first"};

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
          const std::string by = r.chosen_by ? "chosen by model " + std::to_string(*r.chosen_by)
                                             : "chosen by no model";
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

void Browser(Workbench& wb, ViewState& v) {
  RowFilter f = wb.filter();
  int label = f.label ? 1 + static_cast<int>(*f.label == storage::Label::kSuccess   ? 0
                                             : *f.label == storage::Label::kFailure ? 1
                                                                                    : 2)
                      : 0;
  int outcome = !f.outcome                                 ? 0
                : *f.outcome == storage::Outcome::kSuccess ? 1
                : *f.outcome == storage::Outcome::kFailure ? 2
                                                           : 3;
  int predicted = f.predicted_success ? (*f.predicted_success ? 1 : 2) : 0;
  int source = f.source ? 1 + static_cast<int>(*f.source) : 0;
  bool changed = false;
  // two filters a line, each a field and its name; the fields share what the names leave
  const ImGuiStyle& style = ImGui::GetStyle();
  const float names = ImGui::CalcTextSize("predicted").x + ImGui::CalcTextSize("chosen by").x;
  const float field = std::clamp((ImGui::GetContentRegionAvail().x - names -
                                  3 * style.ItemInnerSpacing.x - style.ItemSpacing.x) /
                                     2,
                                 60.0f, 140.0f);
  ImGui::PushItemWidth(field);
  changed |= ImGui::Combo("label", &label, kLabelNames, 4);
  ImGui::SameLine();
  changed |= ImGui::Combo("outcome", &outcome, kOutcomeNames, 4);
  changed |= ImGui::Combo("predicted", &predicted, kPredictedNames, 3);
  ImGui::SameLine();
  changed |= ImGui::Combo("source", &source, kSourceNames, 5);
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
  if (ImGui::Combo("order", &order, kOrderNames, 5)) wb.SetOrder(static_cast<RowOrder>(order));
  ImGui::SameLine();
  if (ImGui::InputInt("go to id", &v.jump_to, 0, 0, ImGuiInputTextFlags_EnterReturnsTrue)) {
    v.status = wb.Select(v.jump_to) ? "trial " + std::to_string(v.jump_to)
                                    : "no trial " + std::to_string(v.jump_to);
  }
  ImGui::PopItemWidth();
  if (changed) {
    f.label = label == 0 ? std::nullopt
                         : std::optional(label == 1   ? storage::Label::kSuccess
                                         : label == 2 ? storage::Label::kFailure
                                                      : storage::Label::kUnlabelled);
    f.outcome = outcome == 0 ? std::nullopt
                             : std::optional(outcome == 1   ? storage::Outcome::kSuccess
                                             : outcome == 2 ? storage::Outcome::kFailure
                                                            : storage::Outcome::kUnknown);
    f.predicted_success = predicted == 0 ? std::nullopt : std::optional(predicted == 1);
    f.source =
        source == 0 ? std::nullopt : std::optional(static_cast<storage::TrialSource>(source - 1));
    try {
      wb.SetFilter(f);  // label, outcome, prediction, source, part, model, days, review priority
    } catch (const std::invalid_argument& e) {
      v.status = e.what();  // a bad day: the filter stays as it was
    }
  }
  ImGui::Text("%zu of %zu trials", wb.visible().size(), wb.rows().size());
  if (f.trials) {
    // a cell clicked in the failure breakdown or a confusion matrix
    ImGui::SameLine();
    if (ImGui::SmallButton("show all")) wb.SetFilter({});
    ImGui::TextDisabled("only %s", wb.filter().trials_what.c_str());
  }
  TrialTable(wb, v);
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

// The waiting model's cross-validated precision against the share let through, and a slider
// along it: the operator sees precision and rate change before keeping the model.
void OperatingPointControls(RetrainJob& job, float w, float h) {
  const TrainedModel& t = *job.result;
  const int last = static_cast<int>(t.curve.size()) - 1;
  const std::optional<core::OperatingPoint> at =
      job.point >= 0 ? std::optional(t.curve[static_cast<size_t>(std::min(job.point, last))])
                     : PointAt(t.curve, t.model->threshold());
  ImVec2 p = ImGui::GetCursorScreenPos();
  render::Draw(
      ImGui::GetWindowDrawList(), {p.x, p.y, w, h},
      PrecisionRateChart("new model: cross-validated precision by threshold", t.curve, at));
  ImGui::Dummy(ImVec2(w, h));
  ImGui::SameLine();
  ImGui::BeginGroup();
  ImGui::TextUnformatted("operating point (cross-validated)");
  int point =
      at ? static_cast<int>(std::find(t.curve.begin(), t.curve.end(), *at) - t.curve.begin())
         : last;
  ImGui::PushItemWidth(w - 20);
  char label[64];
  std::snprintf(label, sizeof label, "threshold %.4g",
                t.curve[static_cast<size_t>(point)].threshold);
  if (ImGui::SliderInt("##point", &point, 0, last, label)) job.point = point;
  ImGui::PopItemWidth();
  if (at) {
    ImGui::Text("precision %s", RateText(at->true_positives, at->predicted_success).c_str());
    ImGui::Text("lets through %s", RateText(at->predicted_success, at->total).c_str());
  }
  ImGui::TextUnformatted(job.point >= 0 ? "Keep stores the model at this threshold"
                                        : "the learner's default threshold");
  if (job.point >= 0 && ImGui::SmallButton("Default threshold")) job.point = -1;
  ImGui::EndGroup();
}

void RetrainPanel(Workbench& wb, ViewState& v) {
  RetrainJob& job = v.retrain;
  if (!job.open) return;
  ImGui::SetNextWindowSize(ImVec2(820, 0), ImGuiCond_Always);
  ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x * 0.5f, 60), ImGuiCond_Always,
                          ImVec2(0.5f, 0));
  ImGui::SetNextWindowBgAlpha(1.0f);
  ImGui::Begin("Retrain", &job.open,
               ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_AlwaysAutoResize);
  const bool busy = job.running() || job.result;
  int kind = static_cast<int>(job.kind) - 1;  // the kinds are numbered 1, 2, 3
  if (busy) ImGui::BeginDisabled();
  ImGui::RadioButton("linear SVM on (sum h, sum d)", &kind, 0);
  ImGui::SameLine();
  ImGui::RadioButton("random forest on the histogram", &kind, 1);
  ImGui::SameLine();
  ImGui::RadioButton("boosted trees on the histogram", &kind, 2);
  job.kind = static_cast<core::ModelKind>(kind + 1);
  ImGui::PushItemWidth(120);
  if (kind == 0) {
    ImGui::InputDouble("C", &job.params.svm.c, 0, 0, "%.3g");
    ImGui::SameLine();
    ImGui::InputDouble("weight success", &job.params.svm.weight_success, 0, 0, "%.3g");
    ImGui::SameLine();
    ImGui::InputDouble("weight failure", &job.params.svm.weight_failure, 0, 0, "%.3g");
  } else if (kind == 2) {
    ImGui::InputInt("rounds", &job.params.boost.rounds);
    ImGui::SameLine();
    ImGui::InputInt("depth", &job.params.boost.max_depth);
    ImGui::SameLine();
    ImGui::InputDouble("learning rate", &job.params.boost.learning_rate, 0, 0, "%.3g");
  } else {
    ImGui::InputInt("trees", &job.params.forest.num_trees);
    ImGui::SameLine();
    ImGui::InputInt("depth", &job.params.forest.max_depth);
    ImGui::SameLine();
    ImGui::InputDouble("subsample", &job.params.forest.subsample, 0, 0, "%.2f");
  }
  int seed = static_cast<int>(job.params.seed);
  if (ImGui::InputInt("seed", &seed)) job.params.seed = static_cast<uint64_t>(std::max(0, seed));
  ImGui::SameLine();
  ImGui::InputInt("CV folds", &job.folds);
  job.folds = std::clamp(job.folds, 0, 20);
  ImGui::PopItemWidth();
  int labelled = 0;
  for (const auto& r : wb.rows())
    labelled += r.label != storage::Label::kUnlabelled && r.has_features;
  if (ImGui::Button(("Train on the " + std::to_string(labelled) + " labelled trials").c_str())) {
    const auto r = StartRetrain(wb, job);
    if (!r) job.message = r.error();
  }
  if (busy) ImGui::EndDisabled();
  if (job.running() && job.progress) {
    // models trained of all: the final one, then one per cross-validation fold
    const int done = job.progress->done, total = job.progress->total;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
    char text[96];
    std::snprintf(text, sizeof text, "%d of %d models, %.0f s", done, total, s);
    ImGui::SameLine();
    ImGui::ProgressBar(static_cast<float>(done) / static_cast<float>(std::max(1, total)),
                       ImVec2(220, 0), text);
  }
  ImGui::TextUnformatted(job.message.c_str());
  if (job.result) {
    const float w = 390, h = 230;
    ImVec2 p = ImGui::GetCursorScreenPos();
    const TrainedModel& t = *job.result;
    const bool has_point = job.point >= 0 && job.point < static_cast<int>(t.curve.size());
    core::ConfusionMatrix fresh = t.cv ? t.cv->pooled : t.training;
    if (has_point) {
      fresh = core::ConfusionAt(*t.cv, job.prepared->data.y,
                                t.curve[static_cast<size_t>(job.point)].threshold);
    }
    render::Draw(
        ImGui::GetWindowDrawList(), {p.x, p.y, w, h},
        render::ConfusionChart{
            t.cv ? "new model, cross-validated" : "new model, on its training set", fresh});
    const auto current = wb.newest(job.kind);
    if (current) {
      if (const auto m = wb.store().LoadModel(*current)) {
        if (const auto old = CrossValidatedConfusion(m->cv_json))
          render::Draw(
              ImGui::GetWindowDrawList(), {p.x + w + 10, p.y, w, h},
              render::ConfusionChart{
                  "current model " + std::to_string(*current) + ", cross-validated", *old});
      }
    }
    ImGui::Dummy(ImVec2(2 * w + 10, h));
    if (!t.curve.empty()) OperatingPointControls(job, w, h);
    if (ImGui::Button("Keep")) {
      const auto r = KeepRetrained(wb, job);
      v.status = r ? "stored model " + std::to_string(r.value()) : r.error();
    }
    ImGui::SameLine();
    if (ImGui::Button("Discard")) DiscardRetrained(job);
  }
  ImGui::End();
}

void RunPanel(Workbench& wb, ViewState& v) {
  RunJob& job = v.run;
  if (!job.open) return;
  ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x * 0.5f, 80), ImGuiCond_Always,
                          ImVec2(0.5f, 0));
  ImGui::SetNextWindowBgAlpha(1.0f);
  ImGui::Begin("Run a cell", &job.open,
               ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_AlwaysAutoResize);
  const bool running = job.running();
  if (running) ImGui::BeginDisabled();
  int mode = job.discriminator ? 1 : 0;
  ImGui::RadioButton("collect (training mode)", &mode, 0);
  ImGui::SameLine();
  ImGui::RadioButton("pick with the newest model", &mode, 1);
  job.discriminator = mode == 1;
  ImGui::PushItemWidth(120);
  ImGui::InputInt("trials", &job.request.trials);
  job.request.trials = std::clamp(job.request.trials, 1, 100000);
  ImGui::SameLine();
  int seed = static_cast<int>(job.request.seed);
  if (ImGui::InputInt("seed", &seed)) job.request.seed = static_cast<uint64_t>(std::max(0, seed));
  ImGui::PopItemWidth();
  ImGui::PushItemWidth(320);
  ImGui::InputTextWithHint("cell", "empty: simulated, in process; grpc://HOST:PORT",
                           job.cell_url.data(), job.cell_url.size());
  ImGui::PopItemWidth();
  ImGui::Checkbox("fresh pile every trial", &job.request.fresh_pile);
  if (job.discriminator) {
    ImGui::SameLine();
    ImGui::Checkbox("stop on predicted failure", &job.request.stop_on_predicted_failure);
  }
  if (ImGui::Button("Start")) {
    const auto r = StartRun(wb, job);
    v.status = r ? "running " +
                       (job.request.cell.empty() ? std::string("the simulated cell")
                                                 : "the cell at " + job.request.cell) +
                       " into " + wb.store_name()
                 : r.error();
  }
  if (running) ImGui::EndDisabled();
  if (job.progress) {
    const int n = job.progress->trials, total = job.request.trials;
    char overlay[96];
    std::snprintf(overlay, sizeof overlay, "%d / %d trials, %d of %d picks succeeded", n, total,
                  job.progress->successes.load(), job.progress->executed.load());
    ImGui::ProgressBar(static_cast<float>(n) / std::max(1, total), ImVec2(420, 0), overlay);
    if (running) {
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) job.progress->cancel = true;
      if (job.progress->cancel) {
        ImGui::TextDisabled(job.request.cell.empty()
                                ? "cancelling after the current trial..."
                                : "cancelling: the pick in progress is stopped and not written...");
      }
    }
  }
  ImGui::End();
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

void RetrainPanel(Workbench& wb, ViewState& v);
void RunPanel(Workbench& wb, ViewState& v);

}  // namespace

core::Result<core::Unit> StartRetrain(Workbench& wb, RetrainJob& job) {
  using R = core::Result<core::Unit>;
  if (job.running() || job.result)
    return R::Error("a training is running or waiting for keep or discard");
  try {
    job.prepared = PrepareTraining(wb.store(), job.kind);
    job.prepared->data.ValidateForTraining();
  } catch (const std::invalid_argument& e) {
    job.prepared.reset();
    return R::Error(std::string("cannot train: ") + e.what());
  }
  job.started = std::chrono::steady_clock::now();
  job.progress = std::make_shared<RetrainJob::Progress>();
  job.progress->total = ModelsToTrain(job.prepared->data, job.folds);
  // the worker gets its own copy of the data: the store stays on this thread
  job.future = std::async(std::launch::async, [data = job.prepared->data, params = job.params,
                                               folds = job.folds, progress = job.progress] {
    return TrainAndValidate(data, params, folds, [progress](int done, int total) {
      progress->total = total;
      progress->done = done;
    });
  });
  job.message = "training " + std::string(core::ModelKindName(job.kind)) + " on " +
                std::to_string(job.prepared->items.size()) + " labelled trials";
  return R::Ok({});
}

bool PollRetrain(RetrainJob& job, bool block) {
  if (job.running()) {
    if (!block && job.future.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
      return false;
    try {
      job.result = job.future.get();
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
      char buf[64];
      std::snprintf(buf, sizeof buf, " in %.2f s", s);
      job.message = "trained" + std::string(buf) + ": keep or discard";
    } catch (const std::exception& e) {
      job.message = std::string("training failed: ") + e.what();
      job.prepared.reset();
    }
  }
  return job.result.has_value();
}

core::Result<int64_t> KeepRetrained(Workbench& wb, RetrainJob& job) {
  using R = core::Result<int64_t>;
  if (!job.result || !job.prepared) return R::Error("no trained model to keep");
  if (job.point >= 0 && job.point < static_cast<int>(job.result->curve.size())) {
    ApplyOperatingPoint(*job.result, job.prepared->data,
                        job.result->curve[static_cast<size_t>(job.point)]);
  }
  job.point = -1;
  const StoredTraining stored =
      KeepTraining(wb.store(), *job.prepared, job.params, std::move(*job.result));
  job.result.reset();
  job.prepared.reset();
  job.message = "kept as model " + std::to_string(stored.model_id);
  wb.Reload();
  return R::Ok(stored.model_id);
}

core::Result<core::Unit> ChooseOperatingPoint(RetrainJob& job, double target) {
  using R = core::Result<core::Unit>;
  if (!job.result) return R::Error("no trained model waiting for keep or discard");
  if (!(target > 0 && target <= 1)) return R::Error("target precision must be in (0, 1]");
  if (job.result->curve.empty()) return R::Error("the model was not cross-validated");
  if (!job.prepared) return R::Error("the waiting model's training set is not at hand");
  const auto point = core::PointForPrecision(ReachableCurve(*job.result, job.prepared->data),
                                             target, kMinOperatingPointSupport);
  if (!point) {
    return R::Error("no threshold reaches precision " + std::to_string(target) +
                    " in cross-validation with at least " +
                    std::to_string(kMinOperatingPointSupport) + " picks predicted to succeed");
  }
  job.point =
      static_cast<int>(std::find(job.result->curve.begin(), job.result->curve.end(), *point) -
                       job.result->curve.begin());
  return R::Ok({});
}

void DiscardRetrained(RetrainJob& job) {
  job.point = -1;
  job.result.reset();
  job.prepared.reset();
  job.message = "discarded";
}

RunJob::~RunJob() {
  if (thread.joinable()) {
    progress->cancel = true;
    thread.join();
  }
}

core::Result<core::Unit> StartRun(Workbench& wb, RunJob& job) {
  using R = core::Result<core::Unit>;
  if (job.running()) return R::Error("a run is going on");
  if (job.thread.joinable()) job.thread.join();
  job.request.store = wb.store().location();
  job.request.cell = std::string(job.cell_url.data());
  if (!job.request.cell.empty() && !job.request.cell.starts_with("grpc://") &&
      !job.request.cell.starts_with("grpcs://")) {
    return R::Error("cell " + job.request.cell +
                    ": must be grpc://HOST:PORT or grpcs://HOST:PORT (empty: the simulated cell)");
  }
  job.request.model.reset();
  if (job.discriminator) {
    job.request.model = wb.newest_rf() ? wb.newest_rf() : wb.newest_svm();
    if (!job.request.model) return R::Error("pick needs a model: retrain one first");
  }
  job.progress = std::make_unique<CellRunProgress>();
  job.reloaded_at = 0;
  job.last_reload = std::chrono::steady_clock::now();
  job.thread = std::thread([request = job.request, progress = job.progress.get()] {
    RunCellTrials(request, *progress);
  });
  return R::Ok({});
}

std::optional<std::string> PollRun(Workbench& wb, RunJob& job, bool force) {
  if (!job.progress) return std::nullopt;
  const int trials = job.progress->trials;
  const auto now = std::chrono::steady_clock::now();
  const bool finished = job.progress->done;
  if (trials != job.reloaded_at &&
      (force || finished || now - job.last_reload > std::chrono::seconds(1))) {
    wb.Reload();
    job.reloaded_at = trials;
    job.last_reload = now;
  }
  if (finished && job.thread.joinable()) {
    job.thread.join();
    std::lock_guard lock(job.progress->mutex);
    if (!job.progress->error.empty()) return job.progress->error;
  }
  return std::nullopt;
}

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
    if (ctrl && ImGui::IsKeyPressed('Z'))
      SetStatus(v, shift ? wb.Redo() : wb.Undo(), shift ? "redo" : "undo");
    if (!ctrl && ImGui::IsKeyPressed('S'))
      SetStatus(v, wb.Relabel(storage::Label::kSuccess, v.reason), "relabel");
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
  Browser(wb, v);
  ImGui::End();

  ImGui::SetNextWindowPos(ImVec2(left, 0));
  ImGui::SetNextWindowSize(ImVec2(center_w, H - status_h));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(4, 4));
  ImGui::Begin("3D view", nullptr, fixed);
  View3D(v, renderer);
  // F over the view focuses; anywhere else it labels failure
  if (!io.WantTextInput && !io.KeyCtrl && ImGui::IsKeyPressed('F') &&
      !ImGui::IsWindowHovered(ImGuiHoveredFlags_ChildWindows))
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
  ImGui::TextUnformatted(v.status.empty() ? "H: keys" : v.status.c_str());
  ImGui::SameLine(W - 330);
  ImGui::TextDisabled("%s  |  undo %s  redo %s", wb.store_name().c_str(),
                      wb.CanUndo() ? "yes" : "no", wb.CanRedo() ? "yes" : "no");
  ImGui::End();
  PollRetrain(v.retrain, false);
  if (const auto error = PollRun(wb, v.run, false)) v.status = "the run stopped: " + *error;
  RetrainPanel(wb, v);
  RunPanel(wb, v);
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
