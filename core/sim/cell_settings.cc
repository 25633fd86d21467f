#include "core/sim/cell_settings.h"

#include <stdexcept>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace binpick::sim {
namespace {

// The settings by JSON path ("group.key"), each a double of the config; integers separately.
std::vector<std::pair<const char*, double*>> Numbers(CellConfig& c) {
  return {{"physics.timestep", &c.physics.timestep},
          {"physics.impratio", &c.physics.impratio},
          {"physics.finger_kp", &c.physics.finger_kp},
          {"physics.finger_force_limit", &c.physics.finger_force_limit},
          {"physics.finger_speed", &c.physics.finger_speed},
          {"physics.weld_time_constant", &c.physics.weld_time_constant},
          {"physics.arm_force_limit", &c.physics.arm_force_limit},
          {"physics.stop_force", &c.physics.stop_force},
          {"physics.stop_filter_time", &c.physics.stop_filter_time},
          {"motion.approach_speed", &c.motion.approach_speed},
          {"motion.close_time", &c.motion.close_time},
          {"motion.lift_height", &c.motion.lift_height},
          {"motion.lift_time", &c.motion.lift_time},
          {"motion.transfer_distance", &c.motion.transfer_distance},
          {"motion.transfer_time", &c.motion.transfer_time},
          {"motion.hold_time", &c.motion.hold_time},
          {"settle.time_limit", &c.settle_time_limit},
          {"settle.speed", &c.settle_speed},
          {"settle.angular_speed", &c.settle_angular_speed},
          {"drop.height", &c.drop_height},
          {"drop.spread", &c.drop_spread},
          {"sensor.depth_unit", &c.sensor.depth_unit},
          {"sensor.min_range", &c.sensor.min_range},
          {"sensor.max_range", &c.sensor.max_range},
          {"sensor.noise_coefficient", &c.sensor.noise_coefficient},
          {"sensor.grazing_start", &c.sensor.grazing_start},
          {"sensor.grazing_limit", &c.sensor.grazing_limit}};
}

std::vector<std::pair<const char*, int*>> Integers(CellConfig& c) {
  return {{"num_parts", &c.num_parts}, {"physics.noslip_iterations", &c.physics.noslip_iterations}};
}

// The JSON pointer of a "group.key" path.
nlohmann::json::json_pointer Pointer(std::string path) {
  for (char& ch : path) ch = ch == '.' ? '/' : ch;
  return nlohmann::json::json_pointer("/" + path);
}

}  // namespace

std::string CellSettingsJson(const CellConfig& config) {
  CellConfig c = config;  // the accessors point into a config they may write
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [path, value] : Numbers(c)) j[Pointer(path)] = *value;
  for (const auto& [path, value] : Integers(c)) j[Pointer(path)] = *value;
  nlohmann::json pose = nlohmann::json::array();
  const Eigen::Matrix4d X = config.X_WC.matrix();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) pose.push_back(X(r, k));
  j["X_WC"] = pose;
  return j.dump();
}

void ApplyCellSettingsJson(std::string_view text, CellConfig& config) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("cell settings: ") + e.what());
  }
  if (!j.is_object()) throw std::invalid_argument("cell settings: not a JSON object");
  for (const auto& [path, value] : Numbers(config)) {
    if (!j.contains(Pointer(path))) continue;
    const nlohmann::json& v = j.at(Pointer(path));
    if (!v.is_number())
      throw std::invalid_argument(std::string("cell settings: ") + path + " is not a number");
    *value = v.get<double>();
  }
  for (const auto& [path, value] : Integers(config)) {
    if (!j.contains(Pointer(path))) continue;
    const nlohmann::json& v = j.at(Pointer(path));
    if (!v.is_number_integer())
      throw std::invalid_argument(std::string("cell settings: ") + path + " is not an integer");
    *value = v.get<int>();
  }
  if (j.contains("X_WC")) {
    const nlohmann::json& p = j.at("X_WC");
    if (!p.is_array() || p.size() != 12)
      throw std::invalid_argument("cell settings: X_WC is not 12 numbers (3 rows of 4)");
    Eigen::Matrix4d X = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 4; ++k) {
        const nlohmann::json& v = p.at(static_cast<size_t>(4 * r + k));
        if (!v.is_number()) throw std::invalid_argument("cell settings: X_WC holds a non-number");
        X(r, k) = v.get<double>();
      }
    }
    config.X_WC = core::Pose(X);
  }
}

}  // namespace binpick::sim
