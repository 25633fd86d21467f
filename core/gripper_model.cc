#include "core/gripper_model.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace binpick::core {

namespace {
constexpr const char* kFormat = "binpick-gripper";
constexpr int kVersion = 1;
}  // namespace

double GripperModel::max_opening() const {
  return 2.0 * (closed_half_opening + link_length * std::sin(max_joint_angle));
}

double GripperModel::OpeningFromJointAngles(std::span<const double> theta) const {
  BINPICK_THROW_UNLESS(theta.size() == 2,
                       "finger joint angles need 2 entries (one per finger), got " << theta.size());
  double opening = 0;
  for (std::size_t k = 0; k < 2; ++k) {
    BINPICK_THROW_UNLESS(std::isfinite(theta[k]) && theta[k] >= min_joint_angle - 1e-12 &&
                             theta[k] <= max_joint_angle + 1e-12,
                         "finger joint angle " << k << " = " << theta[k] << " rad is outside ["
                                               << min_joint_angle << ", " << max_joint_angle
                                               << "]");
    opening += closed_half_opening + link_length * std::sin(theta[k]);
  }
  return opening;
}

void GripperModel::Validate() const {
  auto positive = [](double v, const char* field) {
    BINPICK_THROW_UNLESS(std::isfinite(v) && v > 0,
                         "gripper " << field << " must be > 0, got " << v);
  };
  auto non_negative = [](double v, const char* field) {
    BINPICK_THROW_UNLESS(std::isfinite(v) && v >= 0,
                         "gripper " << field << " must be >= 0, got " << v);
  };
  positive(finger_width, "finger.width");
  positive(finger_thickness, "finger.thickness");
  positive(finger_length, "finger.length");
  BINPICK_THROW_UNLESS(std::isfinite(finger_base_z), "gripper finger_base_z is not finite");
  positive(preshape_opening, "preshape_opening");
  non_negative(approach_distance, "approach_distance");
  non_negative(margin, "margin");
  non_negative(closed_half_opening, "joint.closed_half_opening");
  positive(link_length, "joint.link_length");
  positive(palm_width, "palm.width");
  positive(palm_depth, "palm.depth");
  BINPICK_THROW_UNLESS(
      std::isfinite(min_joint_angle) && std::isfinite(max_joint_angle) &&
          min_joint_angle < max_joint_angle,
      "gripper joint range [" << min_joint_angle << ", " << max_joint_angle << "] is empty");
  BINPICK_THROW_UNLESS(preshape_opening <= max_opening() + 1e-12,
                       "gripper preshape_opening " << preshape_opening
                                                   << " m exceeds the joints' maximum opening "
                                                   << max_opening() << " m");
}

GripperModel ParseGripperModelJson(std::string_view json_text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("gripper file is not valid JSON: ") + e.what());
  }
  BINPICK_THROW_UNLESS(j.is_object(), "gripper file must hold a JSON object");
  BINPICK_THROW_UNLESS(j.value("format", "") == kFormat, "gripper file format must be \""
                                                             << kFormat << "\", got "
                                                             << j.value("format", "(none)"));
  BINPICK_THROW_UNLESS(j.value("version", 0) == kVersion,
                       "gripper file version " << j.value("version", 0)
                                               << " is not supported (this "
                                               << "binpick reads version " << kVersion << ")");
  GripperModel g;
  auto read = [](const nlohmann::json& obj, const char* key, double& out, const std::string& path) {
    if (!obj.contains(key)) return;
    BINPICK_THROW_UNLESS(obj[key].is_number(),
                         "gripper field " << path << key << " must be a number");
    out = obj[key].get<double>();
  };
  g.name = j.value("name", g.name);
  if (j.contains("finger")) {
    const auto& f = j["finger"];
    read(f, "width", g.finger_width, "finger.");
    read(f, "thickness", g.finger_thickness, "finger.");
    read(f, "length", g.finger_length, "finger.");
  }
  read(j, "finger_base_z", g.finger_base_z, "");
  read(j, "preshape_opening", g.preshape_opening, "");
  read(j, "approach_distance", g.approach_distance, "");
  read(j, "margin", g.margin, "");
  if (j.contains("joint")) {
    const auto& jt = j["joint"];
    read(jt, "closed_half_opening", g.closed_half_opening, "joint.");
    read(jt, "link_length", g.link_length, "joint.");
    read(jt, "min_angle", g.min_joint_angle, "joint.");
    read(jt, "max_angle", g.max_joint_angle, "joint.");
  }
  if (j.contains("palm")) {
    const auto& p = j["palm"];
    read(p, "width", g.palm_width, "palm.");
    read(p, "depth", g.palm_depth, "palm.");
  }
  g.Validate();
  return g;
}

std::string GripperModelToJson(const GripperModel& g) {
  nlohmann::ordered_json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["name"] = g.name;
  j["finger"] = {
      {"width", g.finger_width}, {"thickness", g.finger_thickness}, {"length", g.finger_length}};
  j["finger_base_z"] = g.finger_base_z;
  j["preshape_opening"] = g.preshape_opening;
  j["approach_distance"] = g.approach_distance;
  j["margin"] = g.margin;
  j["joint"] = {{"closed_half_opening", g.closed_half_opening},
                {"link_length", g.link_length},
                {"min_angle", g.min_joint_angle},
                {"max_angle", g.max_joint_angle}};
  j["palm"] = {{"width", g.palm_width}, {"depth", g.palm_depth}};
  return j.dump(2);
}

}  // namespace binpick::core
