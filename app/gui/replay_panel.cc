// The workbench's Replay panel: the selected simulated pick executed again on a worker thread,
// then animated in the 3D view on a timeline that marks each contact's first touch.
#include <imgui.h>

#include <algorithm>
#include <cstdio>

#include "app/gui/internal.h"
#include "app/gui/view.h"

namespace binpick::app {

core::Result<core::Unit> StartReplayView(Workbench& wb, ReplayView& view) {
  using R = core::Result<core::Unit>;
  if (view.running()) return R::Error("a replay is being made");
  if (!wb.selected()) return R::Error("no trial selected");
  auto loaded = LoadReplay(wb.store(), *wb.selected());  // the store on this thread only
  if (!loaded) {
    view.message = loaded.error();
    return R::Error(loaded.error());
  }
  CloseReplayView(view);
  view.trial = *wb.selected();
  view.message.clear();
  view.future = std::async(std::launch::async, [setup = std::move(loaded).value()]() mutable {
    if (auto started = StartReplay(setup); !started) throw std::runtime_error(started.error());
    RecordedReplay recorded = RecordReplay(setup, 20);
    return ReplayView::Done{std::move(setup), std::move(recorded)};
  });
  return R::Ok({});
}

bool PollReplayView(ReplayView& view, bool block) {
  if (view.running() &&
      (block || view.future.wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
    try {
      ReplayView::Done done = view.future.get();
      view.setup = std::move(done.setup);
      view.recorded = std::move(done.recorded);
      view.frame = 0;
      view.scene_frame = -1;
      view.playing = true;
    } catch (const std::exception& e) {
      view.message = e.what();
    }
  }
  return view.ready();
}

bool ShowReplayFrame(ReplayView& view, int index) {
  if (!view.ready()) return false;
  view.frame = std::clamp(index, 0, static_cast<int>(view.recorded->frames.size()) - 1);
  return true;
}

void CloseReplayView(ReplayView& view) {
  if (view.running()) view.future.wait();  // the worker owns its cell until it is done
  view = ReplayView{};
}

namespace internal {

const render::Scene* ReplayScene(ReplayView& view) {
  if (!view.ready()) return nullptr;
  if (view.scene_frame != view.frame) {
    const auto [moment, caption] =
        MomentAt(*view.setup, *view.recorded, static_cast<size_t>(view.frame));
    view.scene = render::PickMomentScene(ReplayAssets(*view.setup), moment);
    view.scene.revision = render::NewSceneRevision();
    view.scene_frame = view.frame;
  }
  return &view.scene;
}

void ReplayWindow(Workbench& wb, ViewState& v) {
  ReplayView& r = v.replay;
  if (!r.running() && !r.ready() && r.message.empty()) return;
  PollReplayView(r, false);
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  ImGui::SetNextWindowPos(ImVec2(display.x * 0.5f, display.y - 60), ImGuiCond_FirstUseEver,
                          ImVec2(0.5f, 1.0f));
  ImGui::SetNextWindowSize(ImVec2(std::min(720.0f, display.x * 0.45f), 0), ImGuiCond_FirstUseEver);
  bool open = true;
  ImGui::Begin("Replay", &open, ImGuiWindowFlags_NoCollapse);
  if (r.running()) {
    ImGui::Text("replaying trial %lld ...", static_cast<long long>(r.trial));
  } else if (!r.ready()) {
    ImGui::TextWrapped("cannot replay: %s", r.message.c_str());
  } else {
    const auto& frames = r.recorded->frames;
    const int last = static_cast<int>(frames.size()) - 1;
    // play at the cell's own pace
    if (r.playing) {
      r.played += ImGui::GetIO().DeltaTime;
      while (r.frame < last && r.played >= frames[static_cast<size_t>(r.frame) + 1].time -
                                               frames[static_cast<size_t>(r.frame)].time) {
        r.played -= frames[static_cast<size_t>(r.frame) + 1].time -
                    frames[static_cast<size_t>(r.frame)].time;
        ++r.frame;
      }
      if (r.frame == last) r.playing = false;
    }
    if (ImGui::SmallButton(r.playing ? "pause" : "play")) {
      if (!r.playing && r.frame == last) r.frame = 0;
      r.playing = !r.playing;
      r.played = 0;
    }
    ImGui::SameLine();
    const sim::PickFrame& f = frames[static_cast<size_t>(r.frame)];
    ImGui::Text("trial %lld  t = %.3f s  %s  %s", static_cast<long long>(r.trial), f.time,
                core::PickPhaseName(f.phase).data(),
                r.recorded->comparison.reproduced() ? "(reproduced)" : "(NOT reproduced)");
    ImGui::SetNextItemWidth(-1);
    if (ImGui::SliderInt("##timeline", &r.frame, 0, last, "")) r.playing = false;
    // the contacts' first touches and the phases' ends, marked under the timeline
    const ImVec2 lo = ImGui::GetItemRectMin(), hi = ImGui::GetItemRectMax();
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const float grab = ImGui::GetStyle().GrabMinSize;
    auto x_of = [&](int k) {
      return lo.x + grab / 2 + (hi.x - lo.x - grab) * static_cast<float>(k) / std::max(1, last);
    };
    for (int k = 0; k <= last; ++k) {
      if (!frames[static_cast<size_t>(k)].new_contacts.empty())
        dl->AddTriangleFilled(ImVec2(x_of(k), hi.y), ImVec2(x_of(k) - 4, hi.y + 7),
                              ImVec2(x_of(k) + 4, hi.y + 7), IM_COL32(250, 140, 50, 255));
      if (k < last &&
          frames[static_cast<size_t>(k) + 1].phase != frames[static_cast<size_t>(k)].phase)
        dl->AddLine(ImVec2(x_of(k), lo.y), ImVec2(x_of(k), hi.y), IM_COL32(200, 200, 200, 160), 2);
    }
    ImGui::Dummy(ImVec2(0, 8));
    const auto [moment, caption] = MomentAt(*r.setup, *r.recorded, static_cast<size_t>(r.frame));
    ImGui::TextUnformatted(caption.c_str());
    ImGui::TextDisabled("orange marks: first touches of a neighbour; lines: phase ends");
  }
  ImGui::End();
  if (!open) {
    CloseReplayView(r);
    v.camera_fitted = false;  // the trial's own view again
  }
  (void)wb;
}

}  // namespace internal
}  // namespace binpick::app
