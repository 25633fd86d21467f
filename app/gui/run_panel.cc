// The Run panel: collect or pick on the simulated cell or a cell server, through the run
// engine `collect` and `pick` use, with their options.
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "app/gui/internal.h"

namespace binpick::app::internal {
namespace {

// The model combo: "newest (model N, kind)" first, then every stored model, newest first.
void ModelCombo(const Workbench& wb, RunJob& job) {
  const std::vector<storage::ModelRecord>& models = wb.models();
  auto name = [](const storage::ModelRecord& m) {
    return "model " + std::to_string(m.id) + " (" + std::string(core::ModelKindName(m.kind)) +
           ", " + std::to_string(m.training_size) + " trials)";
  };
  const std::string newest =
      models.empty() ? "newest (the store has none)" : "newest: " + name(models.back());
  std::string current = newest;
  for (const storage::ModelRecord& m : models) {
    if (job.model == m.id) current = name(m);
  }
  ImGui::PushItemWidth(320);
  if (ImGui::BeginCombo("model", current.c_str())) {
    if (ImGui::Selectable(newest.c_str(), !job.model)) job.model.reset();
    for (auto it = models.rbegin(); it != models.rend(); ++it) {
      if (ImGui::Selectable(name(*it).c_str(), job.model == it->id)) job.model = it->id;
    }
    ImGui::EndCombo();
  }
  ImGui::PopItemWidth();
}

// Perception, workers and the simulated arm's limits: the options `collect` and `pick` share.
void CellOptions(RunJob& job) {
  CellRunRequest& r = job.request;
  int perception = r.perception == Perception::kFrame ? 0 : 1;
  ImGui::TextUnformatted("perception");
  ImGui::SameLine();
  ImGui::RadioButton("frame", &perception, 0);
  ImGui::SameLine();
  ImGui::RadioButton("cloud (the paper's)", &perception, 1);
  r.perception = perception == 0 ? Perception::kFrame : Perception::kCloud;
  ImGui::PushItemWidth(160);
  if (ImGui::BeginCombo("outcome sensor",
                        std::string(core::kOutcomeSensorNames.Name(r.outcome_sensor)).c_str())) {
    for (const auto& [sensor, name] : core::kOutcomeSensorNames.entries) {
      if (ImGui::Selectable(std::string(name).c_str(), sensor == r.outcome_sensor))
        r.outcome_sensor = sensor;
    }
    ImGui::EndCombo();
  }
  if (ImGui::IsItemHovered()) {
    ImGui::SetTooltip(
        "how the simulated cell labels each pick: width (the fingers' opening after the lift), "
        "width+weight, or truth (the simulator's judgement, which no real cell has)");
  }
  ImGui::PopItemWidth();
  ImGui::PushItemWidth(120);
  ImGui::InputInt("workers", &r.workers);
  r.workers = std::clamp(r.workers, 1, 64);
  const bool remote = job.cell_url[0] != '\0';
  if (remote) ImGui::BeginDisabled();
  float force = static_cast<float>(r.arm.force_limit),
        stop = static_cast<float>(r.arm.collision_stop);
  ImGui::InputFloat("arm force limit [N]", &force, 1, 5, "%.1f");
  ImGui::SameLine();
  ImGui::InputFloat("collision stop [N]", &stop, 1, 5, "%.1f");
  r.arm.force_limit = std::max(0.0f, force);
  r.arm.collision_stop = std::max(0.0f, stop);
  if (remote) ImGui::EndDisabled();
  ImGui::PopItemWidth();
  ImGui::Checkbox("fresh pile every trial", &r.fresh_pile);
}

}  // namespace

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
  ImGui::RadioButton("pick with a model", &mode, 1);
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
  CellOptions(job);
  if (job.discriminator) {
    ModelCombo(wb, job);
    ImGui::Checkbox("stop on predicted failure", &job.request.stop_on_predicted_failure);
    ImGui::SameLine();
    int rule = job.request.rule == core::ChoiceRule::kScore ? 1 : 0;
    ImGui::TextUnformatted("choose by");
    ImGui::SameLine();
    ImGui::RadioButton("index", &rule, 0);
    ImGui::SameLine();
    ImGui::RadioButton("score", &rule, 1);
    job.request.rule = rule == 1 ? core::ChoiceRule::kScore : core::ChoiceRule::kIndex;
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

}  // namespace binpick::app::internal
