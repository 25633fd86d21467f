#include "storage/import_meta.h"

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/pick_analysis.h"
#include "storage/formats.h"

namespace binpick::storage {
namespace {

core::Pose PoseFrom(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("position") || !j.contains("quaternion") ||
      !j["position"].is_array() || j["position"].size() != 3 || !j["quaternion"].is_array() ||
      j["quaternion"].size() != 4) {
    throw std::invalid_argument(where +
                                " needs \"position\" [x, y, z] and \"quaternion\" [w, x, y, z]");
  }
  const auto& p = j["position"];
  const auto& q = j["quaternion"];
  return core::PoseFromPositionQuaternion(
      {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()},
      Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                         q[3].get<double>()));
}

std::optional<core::PickPhase> PhaseOf(const nlohmann::json& j, const char* key,
                                       const std::string& where) {
  if (!j.contains(key)) return std::nullopt;
  const auto phase = core::ParsePickPhase(j[key].get<std::string>());
  if (!phase) {
    throw std::invalid_argument(where + ": " + key +
                                " must be approach, closing, lift or transfer");
  }
  return phase;
}

PickRecord PickFrom(const nlohmann::json& j, Outcome outcome,
                    const std::vector<ContactRecord>& contacts, const std::string& where) {
  PickRecord p;
  const std::string result = j["result"].get<std::string>();
  p.result = core::ParsePickResult(result);
  if (!p.result) {
    throw std::invalid_argument(where + ": result '" + result + "' must be " +
                                core::PickResultList());
  }
  if ((*p.result == core::PickResult::kSuccess) != (outcome == Outcome::kSuccess)) {
    throw std::invalid_argument(where + ": result " + result + " contradicts the outcome " +
                                std::string(OutcomeName(outcome)));
  }
  if (j.contains("target_push")) p.target_push = j["target_push"].get<double>();
  if (j.contains("lost_slip")) p.lost_slip = j["lost_slip"].get<double>();
  p.lost_phase = PhaseOf(j, "lost_phase", where);
  if (j.contains("hand_force")) p.hand_force = j["hand_force"].get<double>();
  p.stop_phase = PhaseOf(j, "stop_phase", where);
  if (p.stop_phase.has_value() != (*p.result == core::PickResult::kBlocked)) {
    throw std::invalid_argument(where + ": stop_phase is given exactly when the result is blocked");
  }
  core::PickFacts facts;
  facts.result = p.result;
  facts.target_push = p.target_push;
  facts.lost_phase = p.lost_phase;
  facts.lost_slip = p.lost_slip;
  facts.stop_phase = p.stop_phase;
  facts.peak_hand_force = p.hand_force;
  for (const ContactRecord& c : contacts) {
    facts.contacts.push_back({c.finger, c.part_index, *core::ParsePickPhase(c.phase), c.time,
                              c.peak_force, c.part_moved});
  }
  const core::FirstCause cause = core::NameFirstCause(facts);
  p.cause = cause.cause;
  p.cause_text = cause.text;
  return p;
}

ImportMeta Parse(const nlohmann::json& j, const std::string& where,
                 const core::GripperModel& gripper) {
  if (!j.is_object()) throw std::invalid_argument(where + " must hold a JSON object");
  ImportMeta m;
  if (j.contains("outcome")) {
    m.outcome = ParseOutcome(j["outcome"].get<std::string>());
    if (!m.outcome)
      throw std::invalid_argument(where + ": outcome must be success, failure or unknown");
  }
  if (j.contains("label")) {
    m.label = ParseLabel(j["label"].get<std::string>());
    if (!m.label)
      throw std::invalid_argument(where + ": label must be success, failure or unlabelled");
  }
  if (j.contains("source")) {
    m.source = ParseSource(j["source"].get<std::string>());
    if (!m.source)
      throw std::invalid_argument(where +
                                  ": source must be simulated, real, imported or synthetic");
  }
  if (j.contains("grasp")) {
    const nlohmann::json wrapped = {
        {"format", "binpick-grasps"}, {"version", 1}, {"grasps", {j["grasp"]}}};
    m.grasp = ParseGraspsJson(wrapped.dump(), gripper).at(0);
  }
  if (j.contains("target")) {
    const auto& target = j["target"];
    ImportTarget t;
    t.X_WO = PoseFrom(target, where + ": target");
    t.error = target.value("error", 0.0);
    if (!(t.error >= 0)) {
      throw std::invalid_argument(where + ": target error " + std::to_string(t.error) +
                                  " must be a length >= 0");
    }
    if (target.contains("part")) t.part = target["part"].get<std::string>();
    if (target.contains("mesh")) t.mesh = target["mesh"].get<std::string>();
    m.target = std::move(t);
  }
  if (j.contains("contacts")) {
    if (!j["contacts"].is_array()) throw std::invalid_argument(where + ": contacts must be a list");
    for (const auto& c : j["contacts"]) {
      if (!c.is_object()) throw std::invalid_argument(where + ": each contact must be an object");
      ContactRecord r;
      r.finger = c.value("finger", 1);
      r.part_index = c.value("part_index", 0);
      r.phase = c.value("phase", std::string("approach"));
      if (r.finger < -1 || r.finger > 1) {
        throw std::invalid_argument(where + ": contact finger " + std::to_string(r.finger) +
                                    " must be -1, 0 (the palm) or 1");
      }
      if (!core::ParsePickPhase(r.phase)) {
        throw std::invalid_argument(where + ": contact phase '" + r.phase +
                                    "' must be approach, closing, lift or transfer");
      }
      r.time = c.value("time", 0.0);
      if (c.contains("peak_force")) r.peak_force = c["peak_force"].get<double>();
      if (c.contains("part_moved")) r.part_moved = c["part_moved"].get<double>();
      m.contacts.push_back(std::move(r));
    }
  }
  if (j.contains("result")) {
    m.pick = PickFrom(j, m.outcome.value_or(Outcome::kUnknown), m.contacts, where);
  }
  return m;
}

}  // namespace

ImportMeta ParseImportMeta(std::string_view text, const std::string& where,
                           const core::GripperModel& gripper) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(where + " is not valid JSON: " + e.what());
  }
  try {
    return Parse(j, where, gripper);
  } catch (const nlohmann::json::exception& e) {
    // a field of the wrong type: nlohmann's message names the type it wanted
    throw std::invalid_argument(where + ": a field of the wrong type (" + e.what() + ")");
  }
}

}  // namespace binpick::storage
