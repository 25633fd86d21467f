// The GUI's benchmarks (figures in docs/performance.md): a store of 100,000 trials, opening it
// in the workbench, and headless frames of the whole window with a 100,000-point cloud in the
// 3D view. A plain program; the store is built once in DIR (kept, so reruns skip building).
//   build/bench/binpick_gui_bench [DIR] [FRAMES]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <imgui.h>

#include "app/gui/view.h"
#include "app/gui/workbench.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "core/random.h"
#include "render/headless_ui.h"
#include "render/renderer.h"

namespace {

using namespace binpick;
using Clock = std::chrono::steady_clock;
double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

constexpr int kTrials = 100000;
constexpr int kCloud = 100000;

storage::TrialRecord SmallTrial(core::Rng& rng, int k) {
  storage::TrialRecord t;
  t.source = storage::TrialSource::kSimulated;
  const bool success = core::UniformReal(rng, 0, 1) < 0.5;
  t.outcome = success ? storage::Outcome::kSuccess : storage::Outcome::kFailure;
  t.label = storage::LabelOf(t.outcome);
  core::SweptVolumeFeatures f;
  f.histogram.assign(25, 0);
  f.n = static_cast<int>(core::UniformReal(rng, 0, success ? 60 : 200));
  f.histogram[static_cast<size_t>(k % 25)] = f.n;
  f.sum_h = 0.004 * f.n;
  f.sum_d = 0.002 * f.n;
  t.features = f;
  return t;
}

// A store of kTrials trials in `path`: trial 1 with a kCloud-point cloud and a grasp, the rest
// small, and an SVM with its predictions.
void BuildStore(const std::string& path) {
  const auto t0 = Clock::now();
  auto store = storage::Store::Open(path, storage::Store::Mode::kCreate);
  if (!store) throw std::runtime_error(store.error());
  core::Rng rng(7);
  // trial 1: a 100,000-point cloud on a 0.3 m square with a grasp in the middle
  storage::TrialRecord big = SmallTrial(rng, 0);
  for (int i = 0; i < kCloud; ++i)
    big.cloud.emplace_back(core::UniformReal(rng, -0.15, 0.15), core::UniformReal(rng, -0.15, 0.15),
                           core::UniformReal(rng, 0, 0.03));
  core::Pose X_WG = core::Pose::Identity();
  X_WG.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_WG.translation() = Eigen::Vector3d(0, 0, 0.16);
  storage::CandidateRecord c;
  c.grasp_W = {X_WG, 0.06, 0.03};
  c.fate = core::CandidateFate::kChosen;
  big.candidates.push_back(c);
  big.poses.push_back({});
  big.chosen_candidate = 0;
  big.executed_grasp = c.grasp_W;
  store.value()->AddTrial(big);
  std::vector<storage::TrialRecord> batch;
  for (int k = 1; k < kTrials; ++k) {
    batch.push_back(SmallTrial(rng, k));
    if (batch.size() == 10000 || k == kTrials - 1) {
      store.value()->AddTrials(batch);
      batch.clear();
    }
  }
  app::TrainingParams params;
  app::TrainIntoStore(*store.value(), core::ModelKind::kLinearSvm, params, 0);
  std::printf("built %s: %d trials and an SVM with its predictions in %.1f s\n", path.c_str(),
              kTrials, Ms(Clock::now() - t0) / 1000);
}

// Opens the store in the workbench five times and prints the median; returns the last.
std::unique_ptr<app::Workbench> OpenTimed(const std::string& path) {
  std::vector<double> open;
  std::unique_ptr<app::Workbench> wb;
  for (int i = 0; i < 5; ++i) {
    wb.reset();
    const auto a = Clock::now();
    auto opened = app::Workbench::Open(path, "bench");
    if (!opened) throw std::runtime_error(opened.error());
    wb = std::move(opened).value();
    open.push_back(Ms(Clock::now() - a));
  }
  std::printf(
      "open the %zu-trial store in the workbench (list, predictions, filter): median %.0f ms of "
      "5\n",
      wb->rows().size(), Median(open));
  return wb;
}

// Whole-window frames: still, while orbiting, after letting go (drawn in steps) and the full
// picture at once; prints their medians and the last frame's ImGui draw data.
void MeasureFrames(app::Workbench& wb, app::ViewState& view, render::HeadlessUi& ui,
                   app::TrialAssetCache& assets, int frames) {
  auto draw = [&] { app::DrawWorkbench(wb, view, ui.renderer(), assets); };
  ui.Frame(1600, 1000, draw, 3);  // loads the trial and builds its scene once
  // still frames (the 3D view unchanged: the browser, panels and charts drawn again), and
  // frames while the user orbits the view (the 3D view drawn again every frame, as
  // DrawOptions::Interactive()), then the first frame at rest (the 3D view in full)
  std::vector<double> frame, orbit, build, settle;
  auto timed_draw = [&] {
    const auto a = Clock::now();
    draw();
    build.push_back(Ms(Clock::now() - a));
  };
  for (int i = 0; i < frames; ++i) {
    const auto a = Clock::now();
    ui.Frame(1600, 1000, timed_draw, 1, false);
    frame.push_back(Ms(Clock::now() - a));
  }
  // as the window does: while orbiting the cheap picture every frame; when the user lets go
  // (every fifth frame here) the full picture drawn in steps over the following frames
  view.draw_in_steps = true;
  std::vector<double> stepped;  // the frames after letting go, until the picture is full
  std::vector<int> steps;       // how many frames that took, each time
  const int before = view.redraws;
  for (int i = 0; i < frames; ++i) {
    view.camera.Orbit(3, 1);
    const auto a = Clock::now();
    ui.Frame(1600, 1000, draw, 1, false);
    orbit.push_back(Ms(Clock::now() - a));
    if (i % 5 == 4 || i == frames - 1) {
      int n = 0;
      do {
        const auto b = Clock::now();
        ui.Frame(1600, 1000, draw, 1, false);
        stepped.push_back(Ms(Clock::now() - b));
        ++n;
      } while (!view.drawn.full && n < 1000);
      steps.push_back(n);
    }
  }
  // the headless way, for comparison: the full picture at once on the first frame at rest
  view.draw_in_steps = false;
  for (int i = 0; i < 5; ++i) {
    view.camera.Orbit(3, 1);
    ui.Frame(1600, 1000, draw, 1, false);
    const auto b = Clock::now();
    ui.Frame(1600, 1000, draw, 1, false);
    settle.push_back(Ms(Clock::now() - b));
  }
  const int redraws = view.redraws - before;
  std::printf(
      "still frame, 1600x1000, %zu trials in the browser, %d-point cloud in the 3D view: median "
      "%.1f ms, max %.1f ms (%d frames, drawn to the end as a window would, not read back)\n",
      wb.rows().size(), kCloud, Median(frame), *std::max_element(frame.begin(), frame.end()),
      frames);
  {
    const ImDrawData* dd = ImGui::GetDrawData();
    int cmds = 0;
    for (int i = 0; i < dd->CmdListsCount; ++i) cmds += dd->CmdLists[i]->CmdBuffer.Size;
    std::printf("  ImGui draw data: %d vertices, %d indices, %d lists, %d commands\n",
                dd->TotalVtxCount, dd->TotalIdxCount, dd->CmdListsCount, cmds);
  }
  std::printf(
      "  of which building the widgets (DrawWorkbench, CPU): median %.1f ms; the rest is ImGui's "
      "draw data on the GL context\n",
      Median(build));
  const render::DrawOptions moving = render::DrawOptions::Interactive();
  std::printf(
      "frame while orbiting (3D view drawn with %d points, no multisampling): median %.1f ms, max "
      "%.1f ms (%d frames)\n",
      moving.point_budget, Median(orbit), *std::max_element(orbit.begin(), orbit.end()), frames);
  std::printf(
      "frames after letting go, the full picture drawn in steps of %d points: median %.1f ms, max "
      "%.1f ms (%zu frames; %d to %d frames to the full picture; %d 3D redraws in all)\n",
      app::ViewState::kPointsPerStep, Median(stepped),
      *std::max_element(stepped.begin(), stepped.end()), stepped.size(),
      *std::min_element(steps.begin(), steps.end()), *std::max_element(steps.begin(), steps.end()),
      redraws);
  std::printf(
      "the full picture at once instead (headless snapshots): the first frame at rest %.1f ms "
      "(median of %zu)\n",
      Median(settle), settle.size());
}

// The 3D view's parts, drawn and read back at the size the window gives it.
void MeasureViewParts(app::ViewState& view, render::HeadlessUi& ui, int frames) {
  if (!view.prepared) return;
  const render::DrawOptions moving = render::DrawOptions::Interactive();
  const render::Scene& scene = view.prepared->scene.scene;
  render::Scene no_points = scene;
  no_points.points.clear();
  no_points.revision = render::NewSceneRevision();
  struct Case {
    const char* what;
    const render::Scene* scene;
    render::DrawOptions options;
  };
  const Case cases[] = {{"in full", &scene, {}},
                        {"interactive", &scene, moving},
                        {"in full without the points", &no_points, {}},
                        {"interactive without the points", &no_points, moving}};
  // interactive frames are drawn at half size (as the 3D view does while the camera moves)
  for (const Case& c : cases) {
    const int w = c.options.antialias ? view.drawn.width : std::max(1, view.drawn.width / 2);
    const int h = c.options.antialias ? view.drawn.height : std::max(1, view.drawn.height / 2);
    std::vector<double> t;
    for (int i = 0; i < frames; ++i) {
      view.camera.Orbit(3, 1);
      const auto a = Clock::now();
      (void)ui.renderer().Render(*c.scene, view.camera, w, h, c.options);
      t.push_back(Ms(Clock::now() - a));
    }
    std::printf("  3D view alone %dx%d, %s (drawn and read back): median %.1f ms\n", w, h, c.what,
                Median(t));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir = argc > 1 ? argv[1] : "out/gui_bench";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 30;
  if (frames < 1) {
    std::fprintf(stderr, "binpick_gui_bench: FRAMES must be >= 1, got %s\n", argv[2]);
    return 2;
  }
  try {
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "100k.db").string();
    if (!std::filesystem::exists(path)) BuildStore(path);
    std::unique_ptr<app::Workbench> wb = OpenTimed(path);
    auto ui = app::MakeHeadlessUi();
    app::TrialAssetCache assets(wb->store());
    app::ViewState view;
    wb->Select(1);
    MeasureFrames(*wb, view, *ui, assets, frames);
    MeasureViewParts(view, *ui, frames);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "binpick_gui_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
