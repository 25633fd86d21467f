// The Retrain panel: a model trained on the current labels beside the current one, its
// operating point chosen on its cross-validated curve, then kept or discarded.
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "app/gui/internal.h"
#include "app/workflows/text.h"

namespace binpick::app::internal {

namespace {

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

}  // namespace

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
    // the current model's metrics from the workbench's listing, read at its last reload
    const auto current = wb.newest(job.kind);
    for (const storage::ModelRecord& m : wb.models()) {
      if (m.id != current) continue;
      if (const auto old = CrossValidatedConfusion(m.cv_json))
        render::Draw(ImGui::GetWindowDrawList(), {p.x + w + 10, p.y, w, h},
                     render::ConfusionChart{
                         "current model " + std::to_string(m.id) + ", cross-validated", *old});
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

}  // namespace binpick::app::internal
