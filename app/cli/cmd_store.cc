// binpick init / import (clouds; MCAP depth frames) / trials / show / relabel / undo / redo /
// history / models: the trial store from the command line.
#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/workflows/failure_analysis.h"
#include "app/workflows/stored_features.h"
#include "app/workflows/stores.h"
#include "app/workflows/trial_json.h"
#include "core/file_io.h"
#include "core/numbers.h"
#include "core/target_surface.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"
#include "storage/import_meta.h"
#include "storage/mcap_frames.h"

namespace binpick::app {

using storage::Label;
using storage::Store;

namespace {

// --- init ----------------------------------------------------------------------------------

void RunInit(const std::string& path) {
  std::error_code ec;
  if (storage::IsStoreUrl(path)) {
    // a database is made by its server's administrator (createdb); init puts a store in it
    if (auto existing = Store::Open(path, Store::Mode::kOpenExisting)) {
      throw std::runtime_error(existing.value()->path().string() +
                               " holds a binpick store already; init makes new stores only");
    }
  } else if (std::filesystem::exists(path, ec)) {
    throw std::runtime_error(path + " exists already; init makes new stores only");
  }
  auto store = Store::Open(path, Store::Mode::kCreate);
  if (!store) throw std::runtime_error(store.error());
  std::cout << "created store " << store.value()->path().string() << " (schema version "
            << storage::kSchemaVersion << ")\n";
}

// --- import --------------------------------------------------------------------------------

struct ImportOptions {
  std::string store;
  std::string cloud;
  std::string meta;
  std::string gripper;
  std::string mcap;
  std::string depth_topic, info_topic, world_frame, camera_pose;
};

// "x,y,z,qw,qx,qy,qz" [m] as a pose. @throws std::invalid_argument naming the value.
core::Pose ParsePoseText(const std::string& text) {
  std::vector<double> v;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    const auto x = core::ParseNumber(part);
    if (!x)
      throw std::invalid_argument("--camera-pose: '" + part + "' is not a number (in '" + text +
                                  "')");
    v.push_back(*x);
  }
  if (v.size() != 7)
    throw std::invalid_argument("--camera-pose must be x,y,z,qw,qx,qy,qz, got '" + text + "'");
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (q.norm() < 1e-9)
    throw std::invalid_argument("--camera-pose: the quaternion of '" + text + "' is zero");
  core::Pose X = core::Pose::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return X;
}

// Every depth frame of an MCAP file (a ROS 2 bag or binpick's export) as a trial of source
// real, all in one transaction: a file that fails anywhere leaves the store as it was.
void RunImportMcap(const ImportOptions& o) {
  storage::McapFrameOptions fo;
  fo.depth_topic = o.depth_topic;
  fo.info_topic = o.info_topic;
  fo.world_frame = o.world_frame;
  if (!o.camera_pose.empty()) fo.X_WC = ParsePoseText(o.camera_pose);
  auto store = OpenStore(o.store);
  const auto file = storage::ReadMcapFile(o.mcap);
  if (!file) throw std::runtime_error(file.error());
  const auto frames = storage::DepthFramesOf(file.value(), fo);
  if (!frames) throw std::runtime_error(o.mcap + ": " + frames.error());
  const std::string name = std::filesystem::path(o.mcap).filename().string();
  std::vector<storage::TrialRecord> trials;
  for (const auto& f : frames.value()) {
    storage::TrialRecord t;
    t.source = storage::TrialSource::kReal;
    t.source_detail = name + " " + f.topic + " at " + std::to_string(f.log_time) + " ns, " +
                      f.camera_frame + " in " + f.world_frame;
    t.depth = f.image;
    trials.push_back(std::move(t));
  }
  const auto ids = store->AddTrials(trials);
  std::cout << "imported " << ids.size() << " depth frame(s) of " << frames.value().front().topic
            << " as trials " << ids.front() << "-" << ids.back() << " (source real) into "
            << store->path().string() << "\n";
}

int64_t GripperId(Store& store, const core::GripperModel& gripper) {
  // reuse an identical gripper row
  for (int64_t id = 1;; ++id) {
    const auto g = store.LoadGripper(id);
    if (!g) break;
    if (core::GripperModelToJson(*g) == core::GripperModelToJson(gripper)) return id;
  }
  return store.AddGripper(gripper);
}

void RunImport(const ImportOptions& o) {
  auto store = OpenStore(o.store);
  auto cloud = storage::ReadCloud(o.cloud);
  if (!cloud) throw std::runtime_error(cloud.error());
  const auto& points = cloud.value();
  if (points.empty()) throw std::runtime_error(o.cloud + " has no points");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      const auto bad = std::count_if(points.begin(), points.end(),
                                     [](const Eigen::Vector3f& p) { return !p.allFinite(); });
      throw std::runtime_error(o.cloud + " has " + std::to_string(bad) +
                               " non-finite points (the first is point " + std::to_string(i) +
                               "); remove them before importing");
    }
  }
  storage::TrialRecord t;
  t.source = storage::TrialSource::kImported;
  t.source_detail = std::filesystem::path(o.cloud).filename().string();
  t.cloud = points;
  const core::GripperModel gripper = LoadGripper(o.gripper);
  // everything in the meta file is checked before the store is touched
  std::unique_ptr<core::TargetSurface> surface;
  std::optional<std::pair<std::string, std::vector<uint8_t>>> new_part;  // name, STL bytes
  std::string part_format = "stl";
  if (!o.meta.empty()) {
    auto text = core::ReadTextFile(o.meta);
    if (!text) throw std::runtime_error(text.error());
    const storage::ImportMeta meta = storage::ParseImportMeta(text.value(), o.meta, gripper);
    if (meta.outcome) t.outcome = *meta.outcome;
    t.label = meta.label.value_or(storage::LabelOf(t.outcome));
    if (meta.source) t.source = *meta.source;
    t.executed_grasp = meta.grasp;
    if (meta.target) {
      storage::PartPoseRecord pose;
      pose.X_WO = meta.target->X_WO;
      pose.error = meta.target->error;
      std::optional<core::TriangleMesh> mesh;
      if (meta.target->part) {
        const std::string& name = *meta.target->part;
        pose.part_id = store->FindPart(name);
        if (!pose.part_id)
          throw std::invalid_argument(o.meta + ": no part named " + name + " in the store");
        const auto stored = store->PartMesh(*pose.part_id);
        auto read = storage::ParseMesh(stored->first, stored->second);
        if (!read) throw std::runtime_error("stored part " + name + ": " + read.error());
        mesh = std::move(read).value();
      } else if (meta.target->mesh) {
        std::filesystem::path mesh_path = *meta.target->mesh;
        if (mesh_path.is_relative())
          mesh_path = std::filesystem::path(o.meta).parent_path() / mesh_path;
        auto read = storage::ReadMesh(mesh_path);
        if (!read) throw std::runtime_error(read.error());
        mesh = std::move(read).value();
        auto bytes = core::ReadBinaryFile(mesh_path);
        if (!bytes) throw std::runtime_error(bytes.error());
        const std::string name = mesh_path.stem().string();
        part_format = mesh_path.extension() == ".ply" ? "ply" : "stl";
        pose.part_id = store->FindPart(name);
        if (!pose.part_id) new_part = std::pair{name, std::move(bytes).value()};
      }
      if (mesh) surface = std::make_unique<core::TargetSurface>(*mesh);
      t.poses.push_back(pose);
    }
    t.contacts = meta.contacts;
    if (meta.pick) t.pick = *meta.pick;
  }
  if (t.executed_grasp) {
    const core::FeatureExtractor extractor(gripper, core::FeatureConfig{});
    const core::CloudIndex index(t.cloud);
    std::optional<core::TargetInstance> target;
    if (surface) target = core::TargetInstance{surface.get(), t.poses.at(0).X_WO};
    t.features = extractor.Compute(index, *t.executed_grasp, target ? &*target : nullptr);
  }
  t.gripper_id = GripperId(*store, gripper);
  if (new_part) {
    t.poses.at(0).part_id = store->AddPart(new_part->first, part_format, new_part->second);
  }
  if (!t.poses.empty()) t.part_id = t.poses[0].part_id;
  const int64_t id = store->AddTrial(t);
  std::cout << "imported " << o.cloud << " (" << t.cloud.size() << " points) as trial " << id
            << ": outcome " << storage::OutcomeName(t.outcome) << ", label "
            << storage::LabelName(t.label);
  if (t.features) std::cout << ", " << t.features->n << " points in the swept volume";
  std::cout << "\n";
}

// --- trials, show -----------------------------------------------------------------------------

struct TrialsOptions {
  std::string store;
  std::string label;
  std::string outcome;
  std::string predicted;
  std::string source;
  std::string result;
  std::string cause;
  int64_t model = 0;
  bool json = false;
};

void RunTrials(const TrialsOptions& o) {
  storage::TrialFilter filter = MakeFilter(o.label, o.outcome, o.predicted, o.source, o.model);
  if (!o.result.empty()) {
    filter.result = core::ParsePickResult(o.result);
    if (!filter.result) {
      throw std::invalid_argument("--result must be " + core::PickResultList() + ", got " +
                                  o.result);
    }
  }
  if (!o.cause.empty()) {
    filter.cause = core::ParsePickCause(o.cause);
    if (!filter.cause) {
      std::string names;
      for (core::PickCause c : core::AllPickCauses())
        names += (names.empty() ? "" : ", ") + std::string(core::PickCauseName(c));
      throw std::invalid_argument("--cause must be one of " + names + "; got " + o.cause);
    }
  }
  auto store = OpenStore(o.store);
  if (o.model > 0 && !store->LoadModel(o.model))
    throw std::runtime_error("no model with id " + std::to_string(o.model));
  const auto rows = store->ListTrials(filter);
  if (o.json) {
    nlohmann::ordered_json j = nlohmann::json::array();
    for (const auto& r : rows) {
      nlohmann::ordered_json e = {{"id", r.id},
                                  {"source", storage::SourceName(r.source)},
                                  {"outcome", storage::OutcomeName(r.outcome)},
                                  {"label", storage::LabelName(r.label)}};
      e["result"] =
          r.result ? nlohmann::json(core::PickResultName(*r.result)) : nlohmann::json(nullptr);
      e["cause"] = core::PickCauseName(r.cause);
      if (r.prediction) {
        e["predicted"] = r.prediction->success ? "success" : "failure";
        e["score"] = r.prediction->score;
      } else {
        e["predicted"] = nullptr;
      }
      j.push_back(e);
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::left << std::setw(8) << "id" << std::setw(11) << "source" << std::setw(9)
            << "outcome" << std::setw(12) << "label" << std::setw(14) << "result" << std::setw(23)
            << "cause"
            << "predicted\n";
  for (const auto& r : rows) {
    std::cout << std::setw(8) << r.id << std::setw(11) << storage::SourceName(r.source)
              << std::setw(9) << storage::OutcomeName(r.outcome) << std::setw(12)
              << storage::LabelName(r.label) << std::setw(14)
              << (r.result ? core::PickResultName(*r.result) : "-") << std::setw(23)
              << (r.result ? core::PickCauseName(r.cause) : "-");
    if (r.prediction) {
      std::cout << (r.prediction->success ? "success" : "failure") << " (" << std::setprecision(3)
                << r.prediction->score << ")";
    } else {
      std::cout << "-";
    }
    std::cout << "\n";
  }
  std::cout << rows.size() << " trial(s)\n";
}

void RunShow(const std::string& path, int64_t id, bool json) {
  auto store = OpenStore(path);
  const auto t = store->LoadTrial(id, false);
  if (!t) throw std::runtime_error("no trial with id " + std::to_string(id) + " in " + path);
  const auto history = store->History(id);
  const nlohmann::ordered_json j = TrialJson(*t, history);
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "trial " << t->id << "  " << t->created_at << "  " << storage::SourceName(t->source);
  if (!t->source_detail.empty()) std::cout << " (" << t->source_detail << ")";
  if (t->seed) std::cout << " seed " << *t->seed;
  std::cout << "\n  outcome " << storage::OutcomeName(t->outcome) << ", label "
            << storage::LabelName(t->label) << " (version " << t->label_version << ", "
            << history.size() - 1 << " change(s))\n";
  if (t->status == storage::TrialStatus::kExecuted) {
    std::cout << "  result " << (t->pick.result ? core::PickResultName(*t->pick.result) : "unknown")
              << "; first cause: " << t->pick.cause_text << " ("
              << core::PickCauseName(t->pick.cause) << ")\n";
    const std::string arm =
        ArmText(t->pick.hand_force, t->pick.approach_shortfall, t->pick.stop_phase);
    if (!arm.empty()) std::cout << "  the arm: " << arm << "\n";
  }
  if (t->mode) {
    std::cout << "  " << storage::TrialModeName(*t->mode) << " mode";
    if (t->model_id) std::cout << " (model " << *t->model_id << ")";
    std::cout << ", " << storage::TrialStatusName(t->status);
    if (t->pile_seed)
      std::cout << ", pile " << *t->pile_seed << " pick " << t->pile_pick.value_or(0);
    std::cout << "; " << t->segments.size() << " segment(s)\n";
  }
  if (!t->timings.empty()) {
    std::cout << "  times:";
    for (const auto& [stage, seconds] : t->timings)
      std::cout << " " << stage << " " << seconds << " s";
    std::cout << "\n";
  }
  if (t->features) {
    std::cout << "  features: n " << t->features->n << ", sum_h " << t->features->sum_h
              << " m, sum_d " << t->features->sum_d << " m, " << t->features->removed_as_target
              << " target points removed\n";
  }
  const auto accepted = std::count_if(t->poses.begin(), t->poses.end(),
                                      [](const storage::PartPoseRecord& p) { return p.accepted; });
  std::cout << "  " << t->poses.size() << " part pose(s) (" << accepted << " accepted), "
            << t->candidates.size() << " candidate(s)";
  for (const auto& [fate, n] : j["candidate_fates"].items())
    std::cout << ", " << n.get<int>() << " " << fate;
  std::cout << ", " << t->contacts.size() << " contact(s)\n";
  for (size_t i = 0; i < t->poses.size(); ++i)
    std::cout << "    pose " << i << ": " << PoseText(t->poses[i]) << "\n";
  for (const auto& c : t->contacts) {
    std::cout << "    " << (c.finger == 0 ? "palm" : "finger " + core::FingerName(c.finger))
              << " on "
              << (c.part_index >= 0 ? "part " + std::to_string(c.part_index)
                                    : "an unestimated part")
              << " during " << c.phase << " at " << c.time << " s";
    if (c.peak_force) std::cout << ", peak " << *c.peak_force << " N";
    if (c.part_moved) std::cout << ", moved it " << *c.part_moved * 1000 << " mm";
    std::cout << "\n";
  }
  for (const auto& p : t->predictions) {
    std::cout << "  model " << p.model_id << " predicts "
              << (p.prediction.success ? "success" : "failure") << " (score " << p.prediction.score
              << ")\n";
  }
}

// --- relabel, undo, redo, history ------------------------------------------------------------

void PrintChange(const storage::LabelChange& c) {
  std::cout << "trial " << c.trial_id << ": "
            << (c.old_label ? storage::LabelName(*c.old_label) : "-") << " -> "
            << storage::LabelName(c.new_label) << " (version " << c.version << ", by "
            << c.changed_by;
  if (!c.reason.empty()) std::cout << ": " << c.reason;
  std::cout << ")\n";
}

void RunRelabel(const std::string& path, int64_t id, const std::string& label_text,
                const std::string& reason, const std::string& by, std::optional<int> if_version) {
  const auto label = storage::ParseLabel(label_text);
  if (!label)
    throw std::invalid_argument("label must be success, failure or unlabelled, got '" + label_text +
                                "'");
  auto store = OpenStore(path);
  auto c = store->Relabel(id, *label, WhoIs(by), reason, if_version);
  if (!c) throw std::runtime_error(c.error());
  PrintChange(c.value());
}

void RunUndo(const std::string& path, int64_t id, const std::string& by, bool redo) {
  auto store = OpenStore(path);
  auto c = redo ? store->Redo(id, WhoIs(by)) : store->Undo(id, WhoIs(by));
  if (!c) throw std::runtime_error(c.error());
  PrintChange(c.value());
}

void RunHistory(const std::string& path, int64_t id, bool json) {
  auto store = OpenStore(path);
  if (!store->LoadTrial(id, false))
    throw std::runtime_error("no trial with id " + std::to_string(id) + " in " + path);
  const auto history = store->History(id);
  if (json) {
    nlohmann::ordered_json j = nlohmann::json::array();
    for (const auto& c : history) {
      j.push_back({{"version", c.version},
                   {"old", c.old_label ? nlohmann::json(storage::LabelName(*c.old_label))
                                       : nlohmann::json(nullptr)},
                   {"new", storage::LabelName(c.new_label)},
                   {"by", c.changed_by},
                   {"at", c.changed_at},
                   {"reason", c.reason},
                   {"undone", c.undone_by.has_value()}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  for (const auto& c : history) {
    std::cout << std::left << "v" << std::setw(4) << c.version << std::setw(26) << c.changed_at
              << std::setw(12) << (c.old_label ? storage::LabelName(*c.old_label) : "-") << "-> "
              << std::setw(12) << storage::LabelName(c.new_label) << std::setw(12) << c.changed_by
              << c.reason << (c.undone_by ? "  [undone]" : "") << "\n";
  }
}

// --- models ----------------------------------------------------------------------------------

// The share of cross-validated picks predicted to succeed at the model's threshold.
std::string LetThrough(const nlohmann::json& cv) {
  if (!cv.contains("confusion")) return "n/a";
  const auto& c = cv["confusion"];
  const int predicted =
      c["succeeded_identified_success"].get<int>() + c["failed_identified_success"].get<int>();
  const int total = predicted + c["succeeded_identified_failure"].get<int>() +
                    c["failed_identified_failure"].get<int>();
  return Percent(total > 0 ? std::optional<double>(double(predicted) / total) : std::nullopt);
}

void RunModels(const std::string& path, bool json) {
  auto store = OpenStore(path);
  const auto models = store->ListModels(true);
  if (json) {
    nlohmann::ordered_json j = nlohmann::json::array();
    for (const auto& m : models) {
      j.push_back({{"id", m.id},
                   {"kind", core::ModelKindName(m.kind)},
                   {"created_at", m.created_at},
                   {"training_size", m.training_size},
                   {"training_digest", m.training_digest},
                   {"threshold", core::DeserializeModel(m.bytes)->threshold()},
                   {"params", nlohmann::json::parse(m.params_json)},
                   {"cross_validation", nlohmann::json::parse(m.cv_json)}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::left << std::setw(5) << "id" << std::setw(6) << "kind" << std::setw(26)
            << "created" << std::setw(9) << "trials" << std::setw(18) << "digest" << std::setw(12)
            << "threshold" << std::setw(12) << "cv acc." << std::setw(20) << "cv stop-on-failure"
            << "cv let through\n";
  for (const auto& m : models) {
    const auto cv = nlohmann::json::parse(m.cv_json);
    auto rate = [&cv](const char* key) -> std::optional<double> {
      if (!cv.contains("confusion") || cv["confusion"][key].is_null()) return std::nullopt;
      return cv["confusion"][key].get<double>();
    };
    std::cout << std::setw(5) << m.id << std::setw(6) << core::ModelKindName(m.kind)
              << std::setw(26) << m.created_at << std::setw(9) << m.training_size << std::setw(18)
              << m.training_digest.substr(0, 16) << std::setw(12)
              << core::DeserializeModel(m.bytes)->threshold() << std::setw(12)
              << Percent(rate("accuracy")) << std::setw(20)
              << Percent(rate("precision_of_predicted_success")) << LetThrough(cv) << "\n";
  }
}

// --- check -----------------------------------------------------------------------------------

void RunCheck(const std::string& path) {
  auto store = OpenStore(path);
  const auto ok = store->CheckIntegrity();
  if (!ok) throw std::runtime_error(path + " has problems: " + ok.error());
  std::cout << storage::ShownLocation(path) << ": ok (" << store->TrialCount() << " trials, "
            << store->ListModels().size() << " models, schema version " << storage::kSchemaVersion
            << ")\n";
}

}  // namespace

void RegisterStoreCommands(CLI::App& app) {
  auto check_path = std::make_shared<std::string>();
  CLI::App* check = app.add_subcommand(
      "check", "Check a store: SQLite's integrity and foreign keys, and every trial complete");
  check->add_option("store", *check_path, "Store: a file (SQLite) or a postgresql:// URL")
      ->required();
  check->callback([check_path] { RunCheck(*check_path); });

  auto init_path = std::make_shared<std::string>();
  CLI::App* init = app.add_subcommand("init", "Create an empty trial store");
  init->add_option(
          "store", *init_path,
          "Store to create: a file (SQLite) or an empty PostgreSQL database (postgresql:// URL)")
      ->required();
  init->callback([init_path] { RunInit(*init_path); });

  auto im = std::make_shared<ImportOptions>();
  CLI::App* import = app.add_subcommand(
      "import",
      "Import a point cloud (PCD or PLY) as a trial, or an MCAP file's depth frames as trials");
  import->add_option("store", im->store, "Store: a file (SQLite) or a postgresql:// URL")
      ->required();
  import->add_option("--cloud", im->cloud,
                     "Cloud file (.pcd ascii/binary/binary_compressed, or .ply), world frame");
  import->add_option("--mcap", im->mcap,
                     "MCAP file: a ROS 2 bag's depth images (sensor_msgs/msg/Image 16UC1 or 32FC1, "
                     "with CameraInfo and /tf), or binpick's export; each frame a trial");
  import->add_option("--depth-topic", im->depth_topic,
                     "With --mcap: the image topic (default: the only one)");
  import->add_option("--info-topic", im->info_topic,
                     "With --mcap: the camera info topic (default: the only one)");
  import->add_option(
      "--world-frame", im->world_frame,
      "With --mcap: the frame the camera's pose is taken in (default: the root of its tf tree)");
  import->add_option(
      "--camera-pose", im->camera_pose,
      "With --mcap: x,y,z,qw,qx,qy,qz of the camera in the world, when the file has no tf");
  import->add_option("--meta", im->meta,
                     "Trial meta JSON: outcome, label, grasp, target (docs/storage.md)");
  import->add_option("--gripper", im->gripper,
                     "Gripper JSON (default assets/grippers/hironx.json)");
  import->callback([im] {
    if (!im->mcap.empty() && !im->cloud.empty())
      throw CLI::ValidationError("import", "takes --cloud or --mcap, not both");
  if (!im->mcap.empty()) return RunImportMcap(*im);
  if (im->cloud.empty()) throw CLI::ValidationError("import", "needs --cloud or --mcap");
  RunImport(*im);
});

auto tr = std::make_shared<TrialsOptions>();
CLI::App* trials = app.add_subcommand("trials", "List trials, filtered");
trials->add_option("store", tr->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
trials->add_option("--label", tr->label, "success, failure or unlabelled");
trials->add_option("--outcome", tr->outcome, "success, failure or unknown");
trials->add_option("--predicted", tr->predicted,
                   "success or failure, by --model (default: the newest model)");
trials->add_option("--model", tr->model, "Model whose predictions to show and filter by");
trials->add_option("--source", tr->source, "simulated, real, imported or synthetic");
trials->add_option("--result", tr->result,
                   "Executed picks that ended so: success, missed, dropped, still-in-box, "
                   "wrong-part, blocked");
trials->add_option("--cause", tr->cause,
                   "Executed picks of this first cause (binpick failures lists them)");
trials->add_flag("--json", tr->json, "Print JSON");
trials->callback([tr] { RunTrials(*tr); });

struct TrialArgs {
  std::string store;
  int64_t id = 0;
  bool json = false;
  std::string label;
  std::string reason;
  std::string by;
  std::optional<int> if_version;
};
auto sh = std::make_shared<TrialArgs>();
CLI::App* show = app.add_subcommand("show", "Show one trial");
show->add_option("store", sh->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
show->add_option("trial", sh->id, "Trial id")->required();
show->add_flag("--json", sh->json, "Print JSON");
show->callback([sh] { RunShow(sh->store, sh->id, sh->json); });

auto rl = std::make_shared<TrialArgs>();
CLI::App* relabel = app.add_subcommand("relabel", "Change a trial's label (kept in its history)");
relabel->add_option("store", rl->store, "Store: a file (SQLite) or a postgresql:// URL")
    ->required();
relabel->add_option("trial", rl->id, "Trial id")->required();
relabel->add_option("label", rl->label, "success, failure or unlabelled")->required();
relabel->add_option("--reason", rl->reason, "Why");
relabel->add_option("--by", rl->by, "Who (default $USER)");
relabel
    ->add_option("--if-version", rl->if_version,
                 "Only if the label is still at this version (as 'show' printed it): otherwise "
                 "exit 1 with the label someone else set, and change nothing")
    ->check(CLI::NonNegativeNumber);
relabel->callback([rl] {
  RunRelabel(rl->store, rl->id, rl->label, rl->reason, rl->by, rl->if_version);
});

for (const bool redo : {false, true}) {
  auto un = std::make_shared<TrialArgs>();
  CLI::App* cmd =
      app.add_subcommand(redo ? "redo" : "undo", redo ? "Re-apply the label change undone last"
                                                      : "Undo a trial's newest label change");
  cmd->add_option("store", un->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  cmd->add_option("trial", un->id, "Trial id")->required();
  cmd->add_option("--by", un->by, "Who (default $USER)");
  cmd->callback([un, redo] { RunUndo(un->store, un->id, un->by, redo); });
}

auto hi = std::make_shared<TrialArgs>();
CLI::App* history = app.add_subcommand("history", "A trial's label history");
history->add_option("store", hi->store, "Store: a file (SQLite) or a postgresql:// URL")
    ->required();
history->add_option("trial", hi->id, "Trial id")->required();
history->add_flag("--json", hi->json, "Print JSON");
history->callback([hi] { RunHistory(hi->store, hi->id, hi->json); });

auto mo = std::make_shared<TrialArgs>();
CLI::App* models = app.add_subcommand("models", "List the store's models with their provenance");
models->add_option("store", mo->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
models->add_flag("--json", mo->json, "Print JSON");
models->callback([mo] { RunModels(mo->store, mo->json); });
}  // namespace binpick::app

}  // namespace binpick::app
