#include "app/report/mcap_export.h"

#include <algorithm>
#include <cctype>
#include <ctime>
#include <map>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "app/report/foxglove.h"
#include "app/report/replay_frames.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/trial_json.h"
#include "core/camera.h"
#include "render/pick_scene.h"

namespace binpick::app {
namespace {

constexpr uint64_t kSecond = 1000000000ull;
constexpr uint64_t kSlot = 2 * kSecond;  // a trial's slot without a replay

// "2026-12-25T10:11:12Z" (or with a fractional second) as nanoseconds since the epoch; 0 when
// it is not such a time.
uint64_t EpochNs(const std::string& iso) {
  std::tm tm{};
  if (iso.size() < 19 ||
      std::sscanf(iso.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                  &tm.tm_hour, &tm.tm_min, &tm.tm_sec) != 6) {
    return 0;
  }
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  const time_t t = timegm(&tm);
  return t < 0 ? 0 : static_cast<uint64_t>(t) * kSecond;
}

std::string Slug(const std::string& name) {
  std::string s;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    } else if (!s.empty() && s.back() != '_') {
      s.push_back('_');
    }
  }
  while (!s.empty() && s.back() == '_') s.pop_back();
  return s.empty() ? "unnamed" : s;
}

// The writer's channels by topic, made when first used, each with its well-known schema.
class Channels {
 public:
  explicit Channels(storage::McapWriter& w) : w_(w) {}
  void Write(const std::string& topic, const std::string& schema, uint64_t t,
             const std::string& json) {
    auto it = channels_.find(topic);
    if (it == channels_.end()) {
      auto s = schemas_.find(schema);
      if (s == schemas_.end()) {
        const std::string data = schema.rfind("foxglove.", 0) == 0 ? foxglove::JsonSchema(schema)
                                                                   : R"({"type":"object"})";
        s = schemas_.emplace(schema, w_.AddSchema(schema, "jsonschema", data)).first;
      }
      it = channels_.emplace(topic, w_.AddChannel(topic, s->second, "json")).first;
    }
    w_.Write(it->second, t, json);
  }

 private:
  storage::McapWriter& w_;
  std::map<std::string, uint16_t> schemas_, channels_;
};

// The scene's layers on their topics under `prefix`; `seen` keeps every category sent so far,
// so that a layer a later scene lacks is cleared.
void WriteScene(Channels& ch, const std::string& prefix, uint64_t t, const render::Scene& scene,
                std::vector<std::string>& seen) {
  const auto updates = foxglove::SceneUpdatesJson(t, "world", scene, seen);
  for (const auto& [category, json] : updates) {
    if (std::find(seen.begin(), seen.end(), category) == seen.end()) seen.push_back(category);
    ch.Write(prefix + Slug(category), "foxglove.SceneUpdate", t, json);
  }
}

// The replayed pick in [t, …): returns the time its last frame took [ns], or nullopt (with
// why in `why`) when the trial does not replay.
std::optional<uint64_t> WriteReplay(Channels& ch, const storage::Store& store, int64_t id,
                                    uint64_t t, int every_steps, std::vector<std::string>& seen,
                                    std::string& why) {
  auto setup = PrepareReplay(store, id);
  if (!setup) {
    why = setup.error();
    return std::nullopt;
  }
  ReplaySetup s = std::move(setup).value();
  const RecordedReplay replay = RecordReplay(s, every_steps);
  const render::TrialAssets assets = ReplayAssets(s);
  uint64_t last = 0;
  for (size_t i = 0; i < replay.frames.size(); ++i) {
    const auto [moment, caption] = MomentAt(s, replay, i);
    const uint64_t at = t + static_cast<uint64_t>(std::max(0.0, replay.frames[i].time) * 1e9);
    WriteScene(ch, "/replay/", at, render::PickMomentScene(assets, moment), seen);
    nlohmann::ordered_json state = {{"trial", id},
                                    {"time", replay.frames[i].time},
                                    {"phase", core::PickPhaseName(replay.frames[i].phase)},
                                    {"opening", replay.frames[i].opening},
                                    {"caption", caption},
                                    {"reproduced", replay.comparison.reproduced()}};
    ch.Write("/replay/state", "binpick.ReplayState", at, state.dump());
    last = std::max(last, at - t);
  }
  return last;
}

}  // namespace

McapExportReport ExportMcap(storage::Store& store, const std::vector<int64_t>& trial_ids,
                            const std::filesystem::path& out, const McapExportOptions& o,
                            const RunControl& control) {
  if (trial_ids.empty()) throw std::invalid_argument("no trials to export to " + out.string());
  for (int64_t id : trial_ids) {  // every id checked before anything is written
    if (!store.LoadTrial(id, false))
      throw std::invalid_argument("no trial " + std::to_string(id) + " in " +
                                  store.path().string());
  }
  storage::McapWriter writer(out, o.compression);
  Channels ch(writer);
  TrialAssetCache assets(store);
  render::TrialSceneOptions scene_options;
  scene_options.candidates = true;
  std::vector<std::string> scene_seen, replay_seen;
  McapExportReport report;
  uint64_t t = 0;
  for (size_t k = 0; k < trial_ids.size(); ++k) {
    if (control.cancelled()) throw std::runtime_error("export cancelled; nothing written");
    const int64_t id = trial_ids[k];
    // read once with its sensor data: the cloud is the depth frame's, as Store::LoadCloud says
    const auto loaded = store.LoadTrial(id, true);
    if (!loaded) throw std::invalid_argument("no trial " + std::to_string(id));
    const storage::TrialRecord& trial = *loaded;
    const std::vector<Eigen::Vector3f> cloud =
        trial.depth ? core::DepthImageToCloud(*trial.depth) : trial.cloud;
    const render::TrialScene scene =
        render::BuildTrialScene(TrialViewOf(trial), cloud, assets.For(trial), scene_options);
    if (k == 0) t = EpochNs(trial.created_at);
    ch.Write("/trial", "binpick.Trial", t, TrialJson(trial, store.History(id)).dump());
    std::vector<foxglove::Transform> tf;
    if (trial.depth) {
      tf.push_back({"world", "camera", trial.depth->X_WC});
      ch.Write("/camera/depth", "foxglove.RawImage", t,
               foxglove::RawImageJson(t, "camera", *trial.depth));
      ch.Write("/camera/calibration", "foxglove.CameraCalibration", t,
               foxglove::CameraCalibrationJson(t, "camera", trial.depth->camera));
    }
    if (trial.executed_grasp) tf.push_back({"world", "grasp", trial.executed_grasp->X_WG});
    for (size_t p = 0; p < trial.poses.size(); ++p)
      tf.push_back({"world", "part_" + std::to_string(p), trial.poses[p].X_WO});
    if (!tf.empty())
      ch.Write("/tf", "foxglove.FrameTransforms", t, foxglove::FrameTransformsJson(t, tf));
    for (const auto& layer : scene.scene.points) {
      ch.Write("/points/" + Slug(layer.name), "foxglove.PointCloud", t,
               foxglove::PointCloudJson(t, "world", layer));
    }
    WriteScene(ch, "/scene/", t, scene.scene, scene_seen);
    uint64_t slot = kSlot;
    if (o.replay && trial.source == storage::TrialSource::kSimulated &&
        trial.status == storage::TrialStatus::kExecuted) {
      std::string why;
      if (auto took = WriteReplay(ch, store, id, t, o.replay_every_steps, replay_seen, why)) {
        ++report.replayed;
        slot = std::max(slot, *took + kSecond);
      } else {
        report.not_replayed.push_back("trial " + std::to_string(id) + ": " + why);
      }
    }
    t += slot;
    ++report.trials;
    control.Report(static_cast<int>(k + 1), static_cast<int>(trial_ids.size()),
                   std::to_string(report.replayed) + " replayed");
  }
  writer.Close();
  report.messages = writer.messages();
  report.chunks = writer.chunks();
  std::error_code ec;
  report.bytes = std::filesystem::file_size(out, ec);
  return report;
}

}  // namespace binpick::app
