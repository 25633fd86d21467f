#include "app/report/replay_frames.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "app/report/trial_pictures.h"

namespace binpick::app {
namespace {

// the trial's pose index of each of the cell's parts that a stored contact names
std::map<int, int> PoseOfPart(const storage::TrialRecord& t) {
  std::map<int, int> out;
  for (const storage::ContactRecord& c : t.contacts) {
    if (c.cell_part) out[*c.cell_part] = c.part_index;
  }
  return out;
}

std::string Who(int finger) { return finger == 0 ? "palm" : "finger " + core::FingerName(finger); }

}  // namespace

render::TrialAssets ReplayAssets(const ReplaySetup& setup) {
  render::TrialAssets a;
  a.part_mesh = std::make_shared<const core::TriangleMesh>(setup.config.part.mesh);
  a.gripper = setup.config.gripper;
  a.bin = setup.config.bin.Pieces();
  return a;
}

RecordedReplay RecordReplay(ReplaySetup& setup, int every_steps) {
  RecordedReplay r;
  r.comparison = ReplayPick(
      setup, [&](const sim::PickFrame& f) { r.frames.push_back(f); }, every_steps);
  return r;
}

std::vector<size_t> KeyFrames(const RecordedReplay& replay) {
  const auto& f = replay.frames;
  std::set<size_t> keys;
  for (size_t k = 0; k < f.size(); ++k) {
    if (!f[k].new_contacts.empty()) {
      keys.insert(k);
      break;
    }
  }
  for (size_t k = 0; k + 1 < f.size(); ++k) {
    if (f[k + 1].phase != f[k].phase) keys.insert(k);  // the last frame of each phase
  }
  if (!f.empty()) keys.insert(f.size() - 1);
  return {keys.begin(), keys.end()};
}

std::pair<render::PickMoment, std::string> MomentAt(const ReplaySetup& setup,
                                                    const RecordedReplay& replay, size_t index) {
  BINPICK_THROW_UNLESS(index < replay.frames.size(),
                       "frame " << index << " of a replay of " << replay.frames.size());
  const sim::PickFrame& f = replay.frames[index];
  render::PickMoment m;
  m.X_WO = f.X_WO;
  m.target = setup.trial.pick.target_part.value_or(-1);
  m.touched.assign(f.X_WO.size(), false);
  m.shown.assign(f.X_WO.size(), false);
  const core::Box reach{{-1, -1, -0.5}, {1, 1, 1.5}};  // parts set aside lie beyond it
  for (size_t i = 0; i < f.X_WO.size(); ++i) m.shown[i] = reach.Contains(f.X_WO[i].translation());
  m.X_WG = f.X_WP;
  m.opening = f.opening;
  const std::map<int, int> pose_of = PoseOfPart(setup.trial);
  std::ostringstream caption;
  char line[160];
  std::snprintf(line, sizeof line, "trial %lld  t = %.3f s  %s",
                static_cast<long long>(setup.trial.id), f.time,
                std::string(core::PickPhaseName(f.phase)).c_str());
  caption << line;
  // every contact begun so far marks its part; the caption names those begun in this frame
  int so_far = 0, fresh_count = 0;
  std::string fresh;
  for (size_t k = 0; k <= index; ++k) {
    for (const core::FingerContact& c : replay.frames[k].new_contacts) {
      m.touched[static_cast<size_t>(c.part)] = true;
      ++so_far;
      if (k != index) continue;
      const auto it = pose_of.find(c.part);
      const std::string part = it != pose_of.end() && it->second >= 0
                                   ? "part " + std::to_string(it->second)
                                   : "an unestimated part";
      if (++fresh_count <= 2) fresh += (fresh.empty() ? "" : ", ") + Who(c.finger) + " on " + part;
    }
  }
  caption << "\ncontacts so far: " << so_far;
  if (!fresh.empty()) caption << "\nnew: " << fresh;
  if (fresh_count > 2) caption << " and " << fresh_count - 2 << " more";
  if (index + 1 == replay.frames.size()) {
    caption << "\nresult " << core::PickResultName(replay.comparison.outcome.result);
  }
  return {m, caption.str()};
}

render::Image DrawReplayFrame(render::HeadlessUi& ui, const ReplaySetup& setup,
                              const RecordedReplay& replay, size_t index, int width, int height) {
  const auto [m, text] = MomentAt(setup, replay, index);
  const render::TrialAssets assets = ReplayAssets(setup);
  const render::Scene scene = render::PickMomentScene(assets, m);
  const render::OrbitCamera camera = render::PickCamera(assets, setup.config.motion.lift_height,
                                                        setup.config.motion.transfer_distance,
                                                        static_cast<double>(width) / height);
  const unsigned texture = ui.renderer().Draw(scene, camera, width, height);
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  return ui.Frame(
      width, height, [&] { DrawCaptionedImage(texture, w, h, text); }, 1);
}

render::Image SideBySide(const std::vector<render::Image>& images, int gap) {
  BINPICK_THROW_UNLESS(!images.empty(), "SideBySide: no images");
  int width = 0, height = 0;
  for (const render::Image& im : images) {
    width += im.width + (width > 0 ? gap : 0);
    height = std::max(height, im.height);
  }
  render::Image out = render::Image::Filled(width, height, 20, 22, 26);
  int x0 = 0;
  for (const render::Image& im : images) {
    for (int y = 0; y < im.height; ++y) {
      std::copy_n(im.rgba.begin() + static_cast<ptrdiff_t>(y) * im.width * 4, im.width * 4,
                  out.rgba.begin() + (static_cast<ptrdiff_t>(y) * width + x0) * 4);
    }
    x0 += im.width + gap;
  }
  return out;
}

int WriteReplayFrames(render::HeadlessUi& ui, const ReplaySetup& setup,
                      const RecordedReplay& replay, const std::filesystem::path& dir, int width,
                      int height) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir.string() + ": " + ec.message());
  for (size_t k = 0; k < replay.frames.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%03zu.png", k);
    if (auto w = render::WritePng(dir / name, DrawReplayFrame(ui, setup, replay, k, width, height));
        !w)
      throw std::runtime_error(w.error());
  }
  std::vector<render::Image> strip;
  for (size_t k : KeyFrames(replay))
    strip.push_back(DrawReplayFrame(ui, setup, replay, k, width * 3 / 5, height * 3 / 5));
  if (!strip.empty()) {
    if (auto w = render::WritePng(dir / "strip.png", SideBySide(strip)); !w)
      throw std::runtime_error(w.error());
  }
  return static_cast<int>(replay.frames.size());
}

}  // namespace binpick::app
