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

#include "app/gui_view.h"
#include "app/store_util.h"
#include "app/workbench.h"
#include "core/random.h"
#include "render/headless_ui.h"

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

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir = argc > 1 ? argv[1] : "out/gui_bench";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 30;
  try {
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "100k.db").string();
    if (!std::filesystem::exists(path)) {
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
    std::printf("open the %zu-trial store in the workbench (list, predictions, filter): median %.0f ms of 5\n",
                wb->rows().size(), Median(open));
    auto ui = app::MakeHeadlessUi();
    app::TrialAssetCache assets(wb->store());
    app::ViewState view;
    wb->Select(1);
    auto draw = [&] { app::DrawWorkbench(*wb, view, ui->renderer(), assets); };
    ui->Frame(1600, 1000, draw, 3);  // loads the trial and builds its scene once
    // still frames (the 3D view unchanged: the browser, panels and charts drawn again), and
    // frames while the user orbits the view (the 3D view drawn again every frame)
    std::vector<double> frame, orbit;
    for (int i = 0; i < frames; ++i) {
      const auto a = Clock::now();
      ui->Frame(1600, 1000, draw, 1, false);
      frame.push_back(Ms(Clock::now() - a));
    }
    const int before = view.redraws;
    for (int i = 0; i < frames; ++i) {
      view.camera.Orbit(3, 1);
      const auto a = Clock::now();
      ui->Frame(1600, 1000, draw, 1, false);
      orbit.push_back(Ms(Clock::now() - a));
    }
    std::printf("while orbiting (%d 3D redraws in %d frames): median %.1f ms\n", view.redraws - before,
                frames, Median(orbit));
    // the parts: the 3D view alone (drawn and read back), and ImGui's frame without the 3D view
    std::vector<double> view3d, panels;
    if (view.prepared) {
      for (int i = 0; i < frames; ++i) {
        view.camera.Orbit(3, 1);
        const auto a = Clock::now();
        (void)ui->renderer().Render(view.prepared->scene.scene, view.camera, 864, 950);
        view3d.push_back(Ms(Clock::now() - a));
      }
      std::printf("3D view alone, 864x950, %zu points: median %.1f ms\n",
                  view.prepared->scene.scene.points.front().points.size(), Median(view3d));
    }
    std::printf("still headless frame, 1600x1000, %zu trials in the browser, %d-point cloud in the 3D view: median %.1f ms, max %.1f ms (%d frames, drawn to the end as a window would, not read back)\n",
                wb->rows().size(), kCloud, Median(frame), *std::max_element(frame.begin(), frame.end()),
                frames);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "binpick_gui_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
