#include "app/workflows/assets.h"

#include <stdexcept>

#include "core/file_io.h"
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

core::PartModel LoadPart(const std::string& name_or_path) {
  const std::filesystem::path file = PartFile(name_or_path);
  auto text = core::ReadTextFile(file);
  if (!text) {
    throw std::runtime_error(text.error() + " (built-in parts: l_bracket, flanged_shaft; " +
                             "'binpick make-assets' writes them)");
  }
  std::string mesh_file;
  core::PartModel part;
  try {
    part = core::ParsePartModelJson(text.value(), &mesh_file);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(file.string() + ": " + e.what());
  }
  auto mesh = storage::ReadMesh(file.parent_path() / mesh_file);
  if (!mesh) throw std::runtime_error(mesh.error());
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
  const std::string expected = PartFile(name_or_path).stem().string();
  if (db.part != expected) {
    throw std::invalid_argument(file.string() + " was planned for part '" + db.part + "', not '" +
                                expected + "'");
  }
  return db;
}

sim::CellConfig DefaultCellConfig(const std::string& part, int num_parts,
                                  const std::string& gripper_path) {
  sim::CellConfig config;
  config.gripper = LoadGripper(gripper_path);
  config.part = LoadPart(part);
  config.num_parts = num_parts;
  return config;
}

std::unique_ptr<sim::SimulatedCell> MakeCell(const sim::CellConfig& config) {
  auto cell = sim::SimulatedCell::Create(config);
  if (!cell) throw std::runtime_error(cell.error());
  return std::move(cell).value();
}

}  // namespace binpick::app
