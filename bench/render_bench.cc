// The renderer's benchmarks (figures in docs/performance.md). A plain program: each phase of a
// trial snapshot timed over repeats, median reported.
//   build/bench/binpick_render_bench STORE [TRIAL] [REPEATS]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/report/trial_pictures.h"
#include "app/workflows/stores.h"
#include "render/image.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace binpick;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s STORE [TRIAL] [REPEATS]\n", argv[0]);
    return 2;
  }
  try {
    auto store = app::OpenStore(argv[1]);
    int64_t trial = argc > 2 ? std::atoll(argv[2]) : 0;
    if (trial == 0) {
      // the first executed trial
      for (const auto& row : store->ListTrials())
        if (row.has_features) {
          trial = row.id;
          break;
        }
    }
    const int repeats = argc > 3 ? std::atoi(argv[3]) : 15;
    const auto t0 = Clock::now();
    auto ui = app::MakeHeadlessUi();
    const double init_ms = Ms(Clock::now() - t0);
    app::TrialAssetCache assets(*store);
    app::SnapshotOptions o;  // 1024x768, front view, overlay
    std::vector<double> load, scene, draw, overlay, png, total;
    size_t points = 0, bytes = 0;
    for (int i = 0; i < repeats + 1; ++i) {
      const auto a = Clock::now();
      auto t = store->LoadTrial(trial, false);
      auto cloud = store->LoadCloud(trial);
      if (!t || !cloud) throw std::runtime_error("cannot load trial " + std::to_string(trial));
      const auto b = Clock::now();
      app::PreparedTrial p;
      p.scene =
          render::BuildTrialScene(app::TrialViewOf(*t), cloud.value(), assets.For(*t), o.scene);
      p.trial = std::move(*t);
      // the overlaid snapshot first, on the new scene (its points uploaded), then the plain 3D
      // draw of the same scene (points already on the GPU)
      const auto c = Clock::now();
      const render::Image im = app::DrawTrial(*ui, p, o);
      const auto d = Clock::now();
      const auto encoded = render::EncodePng(im);
      const auto e = Clock::now();
      app::SnapshotOptions plain = o;
      plain.overlay = false;
      const render::Image im3d = app::DrawTrial(*ui, p, plain);
      const auto f = Clock::now();
      points = cloud.value().size();
      bytes = encoded.size();
      if (i == 0) continue;  // warm-up: shaders, font atlas, caches
      load.push_back(Ms(b - a));
      scene.push_back(Ms(c - b));
      overlay.push_back(Ms(d - c));
      png.push_back(Ms(e - d));
      draw.push_back(Ms(f - e));
      // a snapshot: load, scene, one overlaid draw with the upload, PNG
      total.push_back(Ms(e - a));
    }
    std::printf("trial %lld of %s: %zu points, 1024x768, %d repeats (median ms)\n",
                static_cast<long long>(trial), argv[1], points, repeats);
    std::printf("  headless context + ImGui + renderer creation (once): %.1f ms\n", init_ms);
    std::printf("  load trial and cloud      %8.1f\n", Median(load));
    std::printf("  build scene (classify)    %8.1f\n", Median(scene));
    std::printf("  upload + 3D draw + overlay + read back  %8.1f\n", Median(overlay));
    std::printf("  3D draw again + read back (points on the GPU)  %8.1f\n", Median(draw));
    std::printf("  PNG encode (%zu KiB)     %8.1f\n", bytes / 1024, Median(png));
    std::printf("  snapshot total            %8.1f   (goal <= 300 ms)\n", Median(total));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "binpick_render_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
