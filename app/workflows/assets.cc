#include "app/workflows/assets.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>

#include "core/error.h"
#include "core/file_io.h"
#include "core/grasp_planner.h"
#include "storage/cloud_io.h"

namespace binpick::app {

std::filesystem::path AssetsDir() {
  if (const char* env = std::getenv("BINPICK_ASSETS"); env != nullptr && *env != '\0') return env;
  return BINPICK_SOURCE_ASSETS_DIR;
}

core::GripperModel LoadGripper(const std::string& path) {
  const std::filesystem::path file =
      path.empty() ? AssetsDir() / "grippers" / "hironx.json" : std::filesystem::path(path);
  auto text = core::ReadTextFile(file);
  if (!text) throw std::runtime_error(text.error());
  try {
    return core::ParseGripperModelJson(text.value());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(file.string() + ": " + e.what());
  }
}

std::filesystem::path PartFile(const std::string& name_or_path) {
  std::filesystem::path p(name_or_path);
  if (p.extension() == ".json" || name_or_path.find('/') != std::string::npos) return p;
  return AssetsDir() / "parts" / (name_or_path + ".json");
}

namespace {

// The part file without its mesh, and the mesh file's path.
core::PartModel ReadPartFile(const std::string& name_or_path, std::filesystem::path* mesh_path) {
  const std::filesystem::path file = PartFile(name_or_path);
  auto text = core::ReadTextFile(file);
  if (!text) {
    throw std::runtime_error(text.error() + " (built-in parts: l_bracket, flanged_shaft; " +
                             "'binpick make-assets' writes them; a part of your own: " +
                             "'binpick part new MESH --name NAME', docs/parts.md)");
  }
  std::string mesh_file;
  try {
    core::PartModel part = core::ParsePartModelJson(text.value(), &mesh_file);
    *mesh_path = file.parent_path() / mesh_file;
    return part;
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(file.string() + ": " + e.what());
  }
}

}  // namespace

std::filesystem::path PartMeshFile(const std::string& name_or_path) {
  std::filesystem::path mesh;
  ReadPartFile(name_or_path, &mesh);
  return mesh;
}

std::string MeshFormatOf(const std::filesystem::path& mesh_file) {
  std::string ext = mesh_file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".stl" || ext == ".ply") return ext.substr(1);
  throw std::invalid_argument("mesh file " + mesh_file.string() + " must end in .stl or .ply");
}

core::PartModel LoadPart(const std::string& name_or_path) {
  std::filesystem::path mesh_file;
  core::PartModel part = ReadPartFile(name_or_path, &mesh_file);
  auto mesh = storage::ReadMesh(mesh_file);
  if (!mesh) throw std::runtime_error(mesh.error());
  part.mesh = std::move(mesh).value();
  part.Validate();
  return part;
}

core::PartModel StoredPart(const storage::Store& store, int64_t part_id) {
  const std::optional<std::string> name = store.PartName(part_id);
  if (!name) throw std::invalid_argument("no part with id " + std::to_string(part_id));
  const std::optional<std::string> json = store.PartModelJson(part_id);
  if (!json) return LoadPart(*name);  // a store older than schema 12
  const auto stored_mesh = store.PartMesh(part_id);
  BINPICK_DEMAND(stored_mesh.has_value());  // the row named above has its mesh
  std::string mesh_file;
  core::PartModel part;
  try {
    part = core::ParsePartModelJson(*json, &mesh_file);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("the stored part " + *name + ": " + e.what());
  }
  auto mesh = storage::ParseMesh(stored_mesh->first, stored_mesh->second);
  if (!mesh) throw std::invalid_argument("the stored part " + *name + ": " + mesh.error());
  part.mesh = std::move(mesh).value();
  part.Validate();
  return part;
}

std::filesystem::path GraspDatabaseFileOf(const std::string& name_or_path) {
  std::filesystem::path file = PartFile(name_or_path);
  return file.parent_path() / (file.stem().string() + ".grasps.json");
}

storage::GraspDatabaseFile LoadGraspDatabase(const std::string& name_or_path) {
  const std::filesystem::path file = GraspDatabaseFileOf(name_or_path);
  auto text = core::ReadTextFile(file);
  if (!text) {
    throw std::runtime_error(text.error() + " (make it with 'binpick plan-grasps " + name_or_path +
                             "')");
  }
  storage::GraspDatabaseFile db;
  try {
    db = storage::ParseGraspDatabaseJson(text.value());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(file.string() + ": " + e.what());
  }
  std::filesystem::path mesh_file;
  const std::string expected = ReadPartFile(name_or_path, &mesh_file).name;
  if (db.part != expected) {
    throw std::invalid_argument(file.string() + " was planned for part '" + db.part + "', not '" +
                                expected + "'");
  }
  return db;
}

storage::GraspDatabaseFile PlanGraspDatabase(const core::PartModel& part,
                                             const core::GripperModel& gripper, int count,
                                             uint64_t seed) {
  core::GraspPlannerConfig config;
  config.target_count = count > 0 ? count : part.grasp_count;
  config.grip_force = sim::PhysicsSettings{}.finger_force_limit;
  core::Rng rng(seed);
  const std::vector<core::PlannedGrasp> planned = core::PlanGrasps(part, gripper, config, rng);
  if (planned.empty()) {
    throw std::runtime_error("no collision-free antipodal grasp found for " + part.name +
                             " with the " + gripper.name + " (its narrowest section grasped is " +
                             std::to_string(config.min_width * 1000).substr(0, 3) +
                             " mm, its widest the gripper's opening; binpick part check " +
                             "tells whether the part's size is plausible)");
  }
  storage::GraspDatabaseFile db;
  db.part = part.name;
  db.gripper = gripper.name;
  db.seed = seed;
  for (const core::PlannedGrasp& g : planned) {
    db.grasps.push_back(g.record);
    db.widths.push_back(g.width);
  }
  return db;
}

sim::CellConfig DefaultCellConfig(const std::string& part, int num_parts,
                                  const std::string& gripper_path) {
  return CellConfigFor(LoadPart(part), num_parts, gripper_path);
}

sim::CellConfig CellConfigFor(core::PartModel part, int num_parts,
                              const std::string& gripper_path) {
  sim::CellConfig config;
  config.gripper = LoadGripper(gripper_path);
  config.part = std::move(part);
  config.num_parts = num_parts;
  return config;
}

std::unique_ptr<sim::SimulatedCell> MakeCell(const sim::CellConfig& config) {
  auto cell = sim::SimulatedCell::Create(config);
  if (!cell) throw std::runtime_error(cell.error());
  return std::move(cell).value();
}

}  // namespace binpick::app
