#include "app/report/trial_pictures.h"

#include <imgui.h>

#include <cstdio>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "app/workflows/assets.h"
#include "app/workflows/text.h"
#include "core/sim/simulated_cell.h"
#include "storage/cloud_io.h"

namespace binpick::app {

TrialAssetCache::TrialAssetCache(const storage::Store& store)
    : store_(store), bin_(sim::BinModel{}.Pieces()) {}

render::TrialAssets TrialAssetCache::For(const storage::TrialRecord& trial) {
  render::TrialAssets a;
  std::optional<int64_t> part = trial.part_id;
  if (!part)
    for (const auto& p : trial.poses)
      if (p.part_id) part = p.part_id;
  if (part) {
    auto it = meshes_.find(*part);
    if (it == meshes_.end()) {
      std::shared_ptr<const core::TriangleMesh> mesh;
      if (const auto stored = store_.PartMesh(*part)) {
        auto parsed = storage::ParseMesh(stored->first, stored->second);
        if (!parsed)
          throw std::runtime_error("part " + std::to_string(*part) + ": " + parsed.error());
        mesh = std::make_shared<const core::TriangleMesh>(std::move(parsed).value());
      }
      it = meshes_.emplace(*part, mesh).first;
    }
    a.part_mesh = it->second;
  }
  if (trial.gripper_id) {
    auto it = grippers_.find(*trial.gripper_id);
    if (it == grippers_.end()) {
      auto g = store_.LoadGripper(*trial.gripper_id);
      it = grippers_.emplace(*trial.gripper_id, g ? *g : LoadGripper("")).first;
    }
    a.gripper = it->second;
  } else {
    a.gripper = LoadGripper("");
  }
  a.features = store_.layout().Config(a.features);
  if (trial.cell_id) {  // the bin of the cell the trial was made on
    auto it = cell_bins_.find(*trial.cell_id);
    if (it == cell_bins_.end()) {
      const auto cell = store_.LoadCell(*trial.cell_id);
      it = cell_bins_.emplace(*trial.cell_id, cell ? cell->bin.Pieces() : bin_).first;
    }
    a.bin = it->second;
  } else if (trial.source == storage::TrialSource::kSimulated) {
    a.bin = bin_;  // simulated before stores kept the cell: the default cell's
  }
  return a;
}

void DrawCaptionedImage(unsigned texture, float width, float height, const std::string& caption) {
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  dl->AddImage(render::TextureId(texture), ImVec2(0, 0), ImVec2(width, height), ImVec2(0, 1),
               ImVec2(1, 0));
  const ImVec2 size = ImGui::CalcTextSize(caption.c_str());
  dl->AddRectFilled(ImVec2(6, 6), ImVec2(18 + size.x, 18 + size.y), IM_COL32(0, 0, 0, 150), 3);
  dl->AddText(ImVec2(12, 12), IM_COL32(240, 240, 240, 255), caption.c_str());
}

std::unique_ptr<render::HeadlessUi> MakeHeadlessUi() {
  auto ui = render::HeadlessUi::Create();
  if (!ui) throw std::runtime_error("cannot render headless: " + ui.error());
  return std::move(ui).value();
}

namespace {

std::string Caption(const storage::TrialRecord& t, const render::TrialScene& scene) {
  std::ostringstream o;
  o << "trial " << t.id << "  |  " << storage::SourceName(t.source);
  if (t.mode) o << ", " << storage::TrialModeName(*t.mode);
  o << ", " << storage::TrialStatusName(t.status) << "  |  outcome "
    << storage::OutcomeName(t.outcome) << ", label " << storage::LabelName(t.label);
  if (t.features) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "\nn = %d   sum h = %.4f m   sum d = %.4f m   (%d target points removed)",
                  t.features->n, t.features->sum_h, t.features->sum_d, scene.target);
    o << buf;
  }
  for (const auto& p : t.predictions) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "\nmodel %lld: %s (score %.3f)",
                  static_cast<long long>(p.model_id), p.prediction.success ? "success" : "failure",
                  p.prediction.score);
    o << buf;
  }
  return o.str();
}

}  // namespace

render::TrialView TrialViewOf(const storage::TrialRecord& trial) {
  render::TrialView v;
  v.id = trial.id;
  for (const core::Segment& g : trial.segments) v.segments.push_back({g.indices});
  for (const storage::PartPoseRecord& p : trial.poses)
    v.poses.push_back({p.X_WO, p.X_WO_true, p.accepted});
  for (const storage::CandidateRecord& c : trial.candidates)
    v.candidates.push_back({c.object, c.grasp_W, c.fate});
  v.chosen_candidate = trial.chosen_candidate;
  v.executed_grasp = trial.executed_grasp;
  return v;
}

PreparedTrial PrepareTrial(storage::Store& store, TrialAssetCache& assets, int64_t trial_id,
                           const render::TrialSceneOptions& options) {
  auto trial = store.LoadTrial(trial_id, false);
  if (!trial)
    throw std::invalid_argument("no trial " + std::to_string(trial_id) + " in " +
                                store.path().string());
  auto cloud = store.LoadCloud(trial_id);
  if (!cloud) throw std::runtime_error(cloud.error());
  PreparedTrial p;
  p.scene =
      render::BuildTrialScene(TrialViewOf(*trial), cloud.value(), assets.For(*trial), options);
  p.trial = std::move(*trial);
  return p;
}

render::Image TrialSnapshot(render::HeadlessUi& ui, storage::Store& store, TrialAssetCache& assets,
                            int64_t trial_id, const SnapshotOptions& o) {
  return DrawTrial(ui, PrepareTrial(store, assets, trial_id, o.scene), o);
}

render::Image DrawTrial(render::HeadlessUi& ui, const PreparedTrial& prepared,
                        const SnapshotOptions& o) {
  const render::TrialScene& scene = prepared.scene;
  const render::OrbitCamera camera =
      render::TrialCamera(scene, o.view, static_cast<double>(o.width) / o.height);
  const unsigned texture = ui.renderer().Draw(scene.scene, camera, o.width, o.height);
  if (!o.overlay) return ui.renderer().ReadBack();
  const std::string caption = Caption(prepared.trial, scene);
  const auto legend = render::TrialLegend(o.scene);
  const float w = static_cast<float>(o.width), h = static_cast<float>(o.height);
  return ui.Frame(
      o.width, o.height,
      [&] {
        DrawCaptionedImage(texture, w, h, caption);
        ImDrawList* dl = ImGui::GetBackgroundDrawList();
        const float fh = ImGui::GetFontSize();
        float lw = 0;
        for (const auto& e : legend) lw = std::max(lw, ImGui::CalcTextSize(e.name.c_str()).x);
        const float x0 = w - lw - 40, y0 = h - 12 - fh * static_cast<float>(legend.size()) - 8;
        dl->AddRectFilled(ImVec2(x0 - 6, y0 - 6), ImVec2(w - 6, h - 6), IM_COL32(0, 0, 0, 150), 3);
        float y = y0;
        for (const auto& e : legend) {
          dl->AddRectFilled(
              ImVec2(x0, y + 3), ImVec2(x0 + 12, y + fh - 3),
              ImGui::ColorConvertFloat4ToU32(ImVec4(e.color.r, e.color.g, e.color.b, 1)));
          dl->AddText(ImVec2(x0 + 20, y), IM_COL32(235, 235, 235, 255), e.name.c_str());
          y += fh;
        }
      },
      1);
}

render::LineChart PrecisionRateChart(const std::string& title,
                                     const std::vector<core::OperatingPoint>& curve,
                                     const std::optional<core::OperatingPoint>& at) {
  render::LineChart chart;
  chart.title = title;
  chart.x_label = "picks let through [%]";
  chart.y_label = "precision [%]";
  chart.y_range = std::pair{0.0, 100.0};
  render::LineSeries line{"precision", {}, {}, {0.95f, 0.75f, 0.25f, 1}};
  for (const core::OperatingPoint& p : curve) {
    if (!p.precision()) continue;
    line.x.push_back(100 * p.rate());
    line.y.push_back(100 * *p.precision());
  }
  chart.series.push_back(std::move(line));
  if (at && at->precision()) {
    std::ostringstream name;
    name << std::fixed << std::setprecision(1) << "threshold: " << 100 * *at->precision()
         << " % at " << 100 * at->rate() << " %";
    chart.series.push_back(
        {name.str(), {100 * at->rate()}, {100 * *at->precision()}, {0.35f, 0.85f, 0.45f, 1}});
  }
  return chart;
}

}  // namespace binpick::app
