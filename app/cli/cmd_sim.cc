// binpick make-assets / plan-grasps / sim-scene / sim-grasp: the simulated cell's assets and a
// pile or a single pick from the command line.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/workflows/assets.h"
#include "core/file_io.h"
#include "core/grasp_planner.h"
#include "core/part_model.h"
#include "core/png.h"
#include "core/sim/simulated_cell.h"
#include "storage/cloud_io.h"
#include "storage/codecs.h"
#include "storage/formats.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

nlohmann::ordered_json PoseJson(const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d p = X.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

void Check(const core::Result<core::Unit>& r) {
  if (!r) throw std::runtime_error(r.error());
}

void MakeAssets(const std::string& out_dir) {
  const fs::path dir = out_dir.empty() ? AssetsDir() / "parts" : fs::path(out_dir);
  fs::create_directories(dir);
  for (const std::string& name : core::BuiltInPartNames()) {
    const core::PartModel part = core::MakeBuiltInPart(name);
    Check(storage::WriteMeshStl(dir / (name + ".stl"), part.mesh));
    Check(core::WriteTextFileAtomic(dir / (name + ".json"),
                                    core::PartModelToJson(part, name + ".stl")));
    std::cout << "wrote " << (dir / (name + ".json")).string() << " and " << name << ".stl ("
              << part.mesh.faces.size() << " triangles, " << part.pieces.size()
              << " collision pieces, " << std::fixed << std::setprecision(1) << part.Mass() * 1000
              << " g)\n";
  }
}

// `count` 0: the part file's grasp_count.
void PlanGraspsCommand(const std::string& part_name, const std::string& out, uint64_t seed,
                       int count, const std::string& gripper_path) {
  const core::PartModel part = LoadPart(part_name);
  const core::GripperModel gripper = LoadGripper(gripper_path);
  const auto start = std::chrono::steady_clock::now();
  const storage::GraspDatabaseFile db = PlanGraspDatabase(part, gripper, count, seed);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const fs::path file = out.empty() ? GraspDatabaseFileOf(part_name) : fs::path(out);
  Check(core::WriteTextFileAtomic(file, storage::GraspDatabaseToJson(db)));
  std::cout << "planned " << db.grasps.size() << " grasps for " << part.name << " in " << std::fixed
            << std::setprecision(2) << seconds << " s; stability index from "
            << db.grasps.back().stability << " to " << db.grasps.front().stability << "; wrote "
            << file.string() << "\n";
  if (static_cast<int>(db.grasps.size()) < count) {
    std::cout << "note: fewer than the " << count << " asked for: the samples ran out\n";
  }
}

// a picture for people: each part in its own colour, the bin light and the floor dark grey,
// shaded by depth, cropped to the bin, each sensor pixel drawn 2 x 2
std::vector<uint8_t> PreviewPng(const core::DepthFrame& frame) {
  static constexpr uint8_t kColours[10][3] = {
      {230, 25, 75},  {60, 180, 75},  {255, 225, 25}, {0, 130, 200},  {245, 130, 48},
      {145, 30, 180}, {70, 240, 240}, {240, 50, 230}, {210, 245, 60}, {250, 190, 212}};
  const core::DepthImage& im = frame.image;
  const int w = im.camera.width, h = im.camera.height;
  int u0 = w, u1 = -1, v0 = h, v1 = -1;
  uint16_t lo = 0xffff, hi = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      if (frame.object[i] < -2 || im.depth[i] == 0) continue;  // floor or no return
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
      lo = std::min(lo, im.depth[i]), hi = std::max(hi, im.depth[i]);
    }
  }
  if (u1 < 0) u0 = 0, u1 = w - 1, v0 = 0, v1 = h - 1;  // nothing but floor: the whole image
  constexpr int kMargin = 8;
  u0 = std::max(0, u0 - kMargin), v0 = std::max(0, v0 - kMargin);
  u1 = std::min(w - 1, u1 + kMargin), v1 = std::min(h - 1, v1 + kMargin);
  const int cw = u1 - u0 + 1, ch = v1 - v0 + 1;
  std::vector<uint8_t> rgb(static_cast<size_t>(cw) * ch * 3, 0);
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      if (im.depth[i] == 0) continue;  // no return: black
      const double near =
          hi > lo ? std::clamp(1.0 - 0.6 * (im.depth[i] - lo) / double(hi - lo), 0.3, 1.0) : 1.0;
      const int id = frame.object[i];
      uint8_t* out = &rgb[(static_cast<size_t>(v - v0) * cw + (u - u0)) * 3];
      for (int c = 0; c < 3; ++c) {
        const double base = id >= 0 ? kColours[id % 10][c] : id == -2 ? 190.0 : 90.0;
        out[c] = static_cast<uint8_t>(std::clamp(base * near, 0.0, 255.0));
      }
    }
  }
  // each sensor pixel as 2 x 2, so that a pile of 200 pixels is big enough to look at
  std::vector<uint8_t> big(rgb.size() * 4);
  for (int y = 0; y < 2 * ch; ++y) {
    for (int x = 0; x < 2 * cw; ++x) {
      for (int c = 0; c < 3; ++c) {
        big[(static_cast<size_t>(y) * 2 * cw + x) * 3 + c] =
            rgb[(static_cast<size_t>(y / 2) * cw + x / 2) * 3 + c];
      }
    }
  }
  return core::EncodeRgbPng(2 * cw, 2 * ch, big);
}

struct SceneOptions {
  uint64_t seed = 1;
  std::string part = "l_bracket";
  int parts = 9;
  std::string gripper;
};

std::unique_ptr<sim::SimulatedCell> PileOf(const SceneOptions& o) {
  auto cell = MakeCell(DefaultCellConfig(o.part, o.parts, o.gripper));
  if (auto pile = cell->NewPile(o.seed); !pile) throw std::runtime_error(pile.error());
  return cell;
}

void SimScene(const SceneOptions& o, const std::string& out_dir) {
  auto cell = PileOf(o);
  auto image = cell->Capture();
  if (!image) throw std::runtime_error(image.error());
  const fs::path dir(out_dir);
  fs::create_directories(dir);
  const core::DepthImage& depth = image.value();
  Check(core::WriteFileAtomic(dir / "depth.png", storage::EncodeDepthPng(depth)));
  const std::vector<Eigen::Vector3f> cloud = core::DepthImageToCloud(depth);
  Check(storage::WriteCloudPcd(dir / "cloud.pcd", cloud));
  const std::string mesh_file = cell->config().part.name + ".stl";
  Check(storage::WriteMeshStl(dir / mesh_file, cell->config().part.mesh));
  Check(core::WriteTextFileAtomic(dir / "scene.xml", cell->SceneMjcf(mesh_file)));

  const std::vector<core::Pose> poses = cell->PartPoses();
  const std::vector<bool> in_bin = cell->PartsInBin();
  Check(core::WriteFileAtomic(dir / "preview.png", PreviewPng(cell->last_frame())));
  std::vector<int> visible(poses.size(), 0);
  for (int32_t id : cell->last_frame().object) {
    if (id >= 0) ++visible[id];
  }
  nlohmann::ordered_json j;
  j["format"] = "binpick-sim-scene";
  j["version"] = 1;
  j["seed"] = o.seed;
  j["part"] = cell->config().part.name;
  const core::PinholeCamera& k = depth.camera;
  j["camera"] = {{"width", k.width},
                 {"height", k.height},
                 {"fx", k.fx},
                 {"fy", k.fy},
                 {"cx", k.cx},
                 {"cy", k.cy},
                 {"depth_unit", depth.depth_unit},
                 {"X_WC", PoseJson(depth.X_WC)}};
  nlohmann::ordered_json parts = nlohmann::ordered_json::array();
  for (size_t i = 0; i < poses.size(); ++i) {
    nlohmann::ordered_json p = PoseJson(poses[i]);
    p["index"] = i;
    p["in_bin"] = static_cast<bool>(in_bin[i]);
    p["visible_pixels"] = visible[i];
    parts.push_back(p);
  }
  j["parts"] = parts;
  j["settle"] = {{"steps", cell->timings().settle_steps},
                 {"cell_time_s", cell->timings().settle_steps * cell->config().physics.timestep}};
  Check(core::WriteTextFileAtomic(dir / "poses.json", j.dump(2) + "\n"));
  std::cout << "pile of " << poses.size() << " " << cell->config().part.name << " (seed " << o.seed
            << ") settled in " << cell->timings().settle_steps << " steps (" << std::fixed
            << std::setprecision(2) << cell->timings().settle << " s); " << cloud.size()
            << " points\n"
            << "wrote " << (dir / "depth.png").string()
            << ", preview.png, cloud.pcd, poses.json, scene.xml, " << mesh_file << "\n";
}

void SimGrasp(const SceneOptions& o, int part_index, int grasp_index, bool json) {
  const storage::GraspDatabaseFile db = LoadGraspDatabase(o.part);
  auto cell = PileOf(o);
  if (part_index < 0 || part_index >= cell->config().num_parts) {
    throw std::invalid_argument("--part " + std::to_string(part_index) + " is not in 0.." +
                                std::to_string(cell->config().num_parts - 1));
  }
  if (grasp_index < 0 || grasp_index >= static_cast<int>(db.grasps.size())) {
    throw std::invalid_argument("--grasp " + std::to_string(grasp_index) + " is not in 0.." +
                                std::to_string(db.grasps.size() - 1) + " (the database of " +
                                db.part + ")");
  }
  const core::GripperModel& gripper = cell->gripper();
  const core::GraspRecord& record = db.grasps[grasp_index];
  const core::Pose X_WO = cell->PartPoses()[part_index];
  core::PickRequest request;
  request.grasp.X_WG = X_WO * record.X_OG;
  request.grasp.preshape_opening = gripper.preshape_opening;
  request.grasp.grasp_opening = gripper.OpeningFromJointAngles(record.finger_joint_angles);
  request.target = part_index;
  auto outcome = cell->Execute(request);
  if (!outcome) throw std::runtime_error(outcome.error());
  const core::PickOutcome& out = outcome.value();
  if (json) {
    nlohmann::ordered_json j;
    j["seed"] = o.seed;
    j["part"] = part_index;
    j["grasp"] = grasp_index;
    j["stability"] = record.stability;
    j["success"] = out.success;
    j["result"] = std::string(core::PickResultName(out.result));
    j["slip"] = out.slip ? nlohmann::json(*out.slip) : nlohmann::json(nullptr);
    j["final_opening"] = out.final_opening;
    j["duration"] = out.duration;
    j["wrist"] = PoseJson(request.grasp.X_WG);
    nlohmann::ordered_json contacts = nlohmann::ordered_json::array();
    for (const core::FingerContact& c : out.contacts) {
      contacts.push_back({{"finger", c.finger},
                          {"part", c.part},
                          {"phase", std::string(core::PickPhaseName(c.phase))},
                          {"time", c.time}});
    }
    j["contacts"] = contacts;
    const sim::CellTimings& tm = cell->timings();
    j["wall_time"] = {{"settle", tm.settle}, {"execute", tm.execute}};
    j["peaks"] = {{"contacts", tm.peak_contacts},
                  {"constraints", tm.peak_constraints},
                  {"stack_bytes", tm.peak_stack_bytes}};
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "seed " << o.seed << ", part " << part_index << ", grasp " << grasp_index
            << " (stability " << std::setprecision(3) << record.stability << ")\n"
            << "outcome: " << (out.success ? "success" : "failure") << " ("
            << core::PickResultName(out.result) << ")";
  if (out.slip)
    std::cout << ", slip " << std::fixed << std::setprecision(1) << *out.slip * 1000 << " mm";
  std::cout << "\n";
  if (out.contacts.empty()) std::cout << "contacts with neighbours: none\n";
  for (const core::FingerContact& c : out.contacts) {
    std::cout << "contact: "
              << (c.finger == 0  ? "palm"
                  : c.finger > 0 ? "finger +y"
                                 : "finger -y")
              << " touched part " << c.part << " during " << core::PickPhaseName(c.phase) << " at "
              << std::fixed << std::setprecision(3) << c.time << " s\n";
  }
}

void AddSceneOptions(CLI::App* cmd, SceneOptions& o) {
  cmd->add_option("--seed", o.seed, "the pile's seed")->capture_default_str();
  cmd->add_option("--part-type", o.part, "part of the pile: a name in assets/parts or a part JSON")
      ->capture_default_str();
  cmd->add_option("--parts", o.parts, "parts in the pile")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_option("--gripper", o.gripper, "gripper JSON (default assets/grippers/hironx.json)");
}

}  // namespace

void RegisterSimCommands(CLI::App& app) {
  {
    auto* cmd = app.add_subcommand("make-assets",
                                   "write the built-in parts (mesh STL and part JSON) to a folder");
    auto out = std::make_shared<std::string>();
    cmd->add_option("--out", *out, "folder (default: the assets folder's parts/)");
    cmd->callback([out] { MakeAssets(*out); });
  }
  {
    auto* cmd = app.add_subcommand("plan-grasps",
                                   "plan a part's grasp database (antipodal "
                                   "grasps with stability index)");
    struct Opts {
      std::string part, out, gripper;
      uint64_t seed = 1;
      int count = 0;  // 0: the part's default
    };
    auto o = std::make_shared<Opts>();
    cmd->add_option("PART", o->part, "a part name in assets/parts or a part JSON")->required();
    cmd->add_option("--out", o->out, "output file (default: PART.grasps.json beside the part)");
    cmd->add_option("--seed", o->seed, "planner seed")->capture_default_str();
    cmd->add_option(
           "--count", o->count,
           "grasps wanted (default: the part file's grasp_count: 1000 for l_bracket, which lies "
           "flat in the bin so most grasps meet its floor or walls; 170, the paper's d = 172, "
           "for flanged_shaft and for parts whose file has none)")
        ->check(CLI::Range(1, 100000));
    cmd->add_option("--gripper", o->gripper, "gripper JSON (default assets/grippers/hironx.json)");
    cmd->callback([o] { PlanGraspsCommand(o->part, o->out, o->seed, o->count, o->gripper); });
  }
  {
    auto* cmd = app.add_subcommand(
        "sim-scene",
        "drop a pile in the simulated cell and write its depth image (16-bit PNG), "
        "cloud (PCD), ground-truth poses (JSON) and MuJoCo model (MJCF)");
    auto o = std::make_shared<SceneOptions>();
    auto out = std::make_shared<std::string>();
    AddSceneOptions(cmd, *o);
    cmd->add_option("--out", *out, "output folder")->required();
    cmd->callback([o, out] { SimScene(*o, *out); });
  }
  {
    auto* cmd = app.add_subcommand(
        "sim-grasp", "execute one grasp of the part's database on one part of a simulated pile");
    auto o = std::make_shared<SceneOptions>();
    auto part = std::make_shared<int>(0);
    auto grasp = std::make_shared<int>(0);
    auto json = std::make_shared<bool>(false);
    AddSceneOptions(cmd, *o);
    cmd->add_option("--part", *part, "index of the part in the pile (poses.json)")->required();
    cmd->add_option("--grasp", *grasp, "index in the part's grasp database")->required();
    cmd->add_flag("--json", *json, "print the outcome as JSON");
    cmd->callback([o, part, grasp, json] { SimGrasp(*o, *part, *grasp, *json); });
  }
}

}  // namespace binpick::app
