#include "app/workflows/trial_json.h"

#include <map>
#include <string>

#include <Eigen/Geometry>

#include "app/workflows/failure_analysis.h"

namespace binpick::app {
namespace {

nlohmann::ordered_json FeaturesJson(const core::SweptVolumeFeatures& f) {
  return {{"n", f.n},
          {"sum_h", f.sum_h},
          {"sum_d", f.sum_d},
          {"removed_as_target", f.removed_as_target},
          {"histogram", f.histogram}};
}

template <typename T>
nlohmann::json Opt(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::ordered_json PoseJson(const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d p = X.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

nlohmann::ordered_json TrialJson(const storage::TrialRecord& t,
                                 const std::vector<storage::LabelChange>& history) {
  std::map<std::string, int> fates;
  for (const auto& c : t.candidates) ++fates[std::string(core::CandidateFateName(c.fate))];
  nlohmann::ordered_json j;
  j["id"] = t.id;
  j["created_at"] = t.created_at;
  j["source"] = storage::SourceName(t.source);
  j["source_detail"] = t.source_detail;
  j["seed"] = t.seed ? nlohmann::json(*t.seed) : nlohmann::json(nullptr);
  j["outcome"] = storage::OutcomeName(t.outcome);
  j["label"] = storage::LabelName(t.label);
  j["label_version"] = t.label_version;
  j["features"] = t.features ? FeaturesJson(*t.features) : nlohmann::ordered_json(nullptr);
  j["executed_grasp"] =
      t.executed_grasp ? PoseJson(t.executed_grasp->X_WG) : nlohmann::ordered_json(nullptr);
  if (t.executed_grasp) {
    j["executed_grasp"]["preshape_opening"] = t.executed_grasp->preshape_opening;
    j["executed_grasp"]["grasp_opening"] = t.executed_grasp->grasp_opening;
  }
  j["poses"] = nlohmann::json::array();
  for (const auto& p : t.poses) {
    auto e = PoseJson(p.X_WO);
    e["part_id"] = p.part_id ? nlohmann::json(*p.part_id) : nlohmann::json(nullptr);
    e["error"] = p.error;
    e["accepted"] = p.accepted;
    e["segment"] = p.segment ? nlohmann::json(*p.segment) : nlohmann::json(nullptr);
    e["inlier_fraction"] =
        p.inlier_fraction ? nlohmann::json(*p.inlier_fraction) : nlohmann::json(nullptr);
    e["violations"] = p.violations ? nlohmann::json(*p.violations) : nlohmann::json(nullptr);
    e["outside"] = p.outside ? nlohmann::json(*p.outside) : nlohmann::json(nullptr);
    e["rejected_by"] = p.rejected_by ? nlohmann::json(*p.rejected_by) : nlohmann::json(nullptr);
    if (p.X_WO_true) e["true"] = PoseJson(*p.X_WO_true);
    j["poses"].push_back(e);
  }
  j["status"] = storage::TrialStatusName(t.status);
  j["mode"] = t.mode ? nlohmann::json(storage::TrialModeName(*t.mode)) : nlohmann::json(nullptr);
  j["model_id"] = t.model_id ? nlohmann::json(*t.model_id) : nlohmann::json(nullptr);
  j["pile_seed"] = t.pile_seed ? nlohmann::json(*t.pile_seed) : nlohmann::json(nullptr);
  j["pile_pick"] = t.pile_pick ? nlohmann::json(*t.pile_pick) : nlohmann::json(nullptr);
  j["segments"] = t.segments.size();
  j["timings"] = nlohmann::ordered_json::object();
  for (const auto& [stage, seconds] : t.timings) j["timings"][stage] = seconds;
  j["candidates"] = t.candidates.size();
  j["candidate_fates"] = fates;
  j["contacts"] = nlohmann::json::array();
  for (const auto& c : t.contacts) {
    nlohmann::ordered_json e = {
        {"finger", c.finger}, {"part_index", c.part_index}, {"phase", c.phase}, {"time", c.time}};
    e["peak_force"] = c.peak_force ? nlohmann::json(*c.peak_force) : nlohmann::json(nullptr);
    e["part_moved"] = c.part_moved ? nlohmann::json(*c.part_moved) : nlohmann::json(nullptr);
    j["contacts"].push_back(e);
  }
  j["pick"] = PickJson(t.pick);
  j["predictions"] = nlohmann::json::array();
  for (const auto& p : t.predictions) {
    j["predictions"].push_back(
        {{"model", p.model_id}, {"success", p.prediction.success}, {"score", p.prediction.score}});
  }
  j["label_changes"] = history.empty() ? 0 : history.size() - 1;
  j["sensed"] = {
      {"sensor", t.sensed.sensor ? nlohmann::json(core::kOutcomeSensorNames.Name(*t.sensed.sensor))
                                 : nlohmann::json(nullptr)},
      {"opening_after_lift", Opt(t.sensed.readings.opening_after_lift)},
      {"held_mass", Opt(t.sensed.readings.held_mass)},
      {"margin", Opt(t.sensed.margin)}};
  j["label_history"] = nlohmann::json::array();
  for (const auto& h : history) {
    j["label_history"].push_back(
        {{"version", h.version},
         {"old_label",
          h.old_label ? nlohmann::json(storage::LabelName(*h.old_label)) : nlohmann::json(nullptr)},
         {"new_label", storage::LabelName(h.new_label)},
         {"changed_by", h.changed_by},
         {"changed_at", h.changed_at},
         {"reason", h.reason},
         {"undoes", Opt(h.undoes)},
         {"undone_by", Opt(h.undone_by)}});
  }
  return j;
}

}  // namespace binpick::app
