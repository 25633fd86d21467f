#include "app/workflows/failure_analysis.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "app/workflows/assets.h"

namespace binpick::app {

std::string_view PoseClassName(PoseClass c) {
  switch (c) {
    case PoseClass::kRight:
      return "right";
    case PoseClass::kOff:
      return "off";
    case PoseClass::kUnknown:
      return "unknown";
  }
  return "unknown";
}

std::string_view PredictionName(std::optional<bool> predicted_success) {
  if (!predicted_success) return "-";
  return *predicted_success ? "success" : "failure";
}

FailureBreakdown BreakDownPicks(const storage::Store& store, std::optional<int64_t> model,
                                const std::vector<int64_t>* only) {
  FailureBreakdown b;
  if (model && !store.LoadModel(*model)) {
    throw std::runtime_error("no model with id " + std::to_string(*model) + " in " +
                             store.path().string());
  }
  if (!model) {
    // the newest model that predicted anything
    const auto models = store.ListModels();
    for (auto it = models.rbegin(); it != models.rend() && !model; ++it) {
      if (!store.Predictions(it->id).empty()) model = it->id;
    }
  }
  b.model = model;
  std::map<int64_t, bool> predicted;
  if (model) {
    for (const auto& [trial, p] : store.Predictions(*model)) predicted[trial] = p.success;
  }
  const core::CauseThresholds th;
  std::map<int64_t, core::PartSymmetry> symmetry;  // by part id, from the part's asset
  auto symmetry_of = [&](std::optional<int64_t> part_id) {
    if (!part_id) return core::PartSymmetry{};
    auto [it, fresh] = symmetry.try_emplace(*part_id);
    if (fresh) {
      try {
        it->second = StoredPart(store, *part_id).Symmetry();
      } catch (const std::exception&) {
        // an older store's part with no part file here: compared without symmetry
      }
    }
    return it->second;
  };
  for (const storage::PickSummary& s : store.ListPicks()) {
    if (only && !std::binary_search(only->begin(), only->end(), s.id)) continue;
    PickRow r;
    r.trial = s.id;
    r.success = s.outcome == storage::Outcome::kSuccess;
    r.result = s.result;
    r.cause = s.cause;
    r.cause_text = s.cause_text;
    if (s.X_WO && s.X_WO_true) {
      r.pose_error = core::ComparePoses(*s.X_WO, *s.X_WO_true, symmetry_of(s.part_id));
      r.pose = r.pose_error->Within(th.pose_translation, th.pose_rotation) ? PoseClass::kRight
                                                                           : PoseClass::kOff;
    }
    if (auto it = predicted.find(s.id); it != predicted.end()) r.predicted_success = it->second;
    b.picks.push_back(std::move(r));
  }
  // cells keyed by (result, cause, pose, prediction); -1 stands for "none" in the key
  using Key = std::tuple<int, int, int, int>;
  std::map<Key, BreakdownCell> cells;
  std::map<core::PickCause, std::vector<int64_t>> by_cause;
  for (const PickRow& r : b.picks) {
    ++b.executed;
    if (!r.success) {
      ++b.failures;
      by_cause[r.cause].push_back(r.trial);
    }
    const Key key{r.result ? static_cast<int>(*r.result) : -1, static_cast<int>(r.cause),
                  static_cast<int>(r.pose), r.predicted_success ? int(*r.predicted_success) : -1};
    BreakdownCell& c = cells[key];
    c.result = r.result;
    c.cause = r.cause;
    c.pose = r.pose;
    c.predicted_success = r.predicted_success;
    c.trials.push_back(r.trial);
  }
  for (auto& [key, cell] : cells) b.cells.push_back(std::move(cell));
  std::stable_sort(b.cells.begin(), b.cells.end(),
                   [](const auto& x, const auto& y) { return x.trials.size() > y.trials.size(); });
  for (core::PickCause c : core::AllPickCauses()) {
    if (auto it = by_cause.find(c); it != by_cause.end())
      b.failures_by_cause.emplace_back(c, it->second);
  }
  return b;
}

nlohmann::ordered_json BreakdownJson(const FailureBreakdown& b) {
  nlohmann::ordered_json j;
  j["model"] = b.model ? nlohmann::json(*b.model) : nlohmann::json(nullptr);
  j["executed"] = b.executed;
  j["failures"] = b.failures;
  j["failures_by_cause"] = nlohmann::ordered_json::object();
  for (const auto& [cause, trials] : b.failures_by_cause)
    j["failures_by_cause"][std::string(core::PickCauseName(cause))] = trials.size();
  j["cells"] = nlohmann::ordered_json::array();
  for (const BreakdownCell& c : b.cells) {
    nlohmann::ordered_json e;
    e["result"] = c.result ? std::string(core::PickResultName(*c.result)) : "unknown";
    e["cause"] = core::PickCauseName(c.cause);
    e["pose"] = PoseClassName(c.pose);
    e["predicted"] = c.predicted_success ? nlohmann::json(PredictionName(c.predicted_success))
                                         : nlohmann::json(nullptr);
    e["count"] = c.trials.size();
    e["trials"] = c.trials;
    j["cells"].push_back(e);
  }
  return j;
}

std::string BreakdownText(const FailureBreakdown& b) {
  std::ostringstream o;
  char line[160];
  o << b.executed << " executed pick(s), " << b.failures << " failure(s)";
  if (b.model) o << "; predictions by model " << *b.model;
  o << "\n";
  if (b.failures > 0) {
    o << "failures by first cause:\n";
    for (const auto& [cause, trials] : b.failures_by_cause) {
      std::snprintf(line, sizeof line, "  %-22s %5zu  %5.1f %%\n",
                    std::string(core::PickCauseName(cause)).c_str(), trials.size(),
                    100.0 * static_cast<double>(trials.size()) / b.failures);
      o << line;
    }
  }
  std::snprintf(line, sizeof line, "%-13s %-22s %-8s %-10s %6s  %s\n", "result", "cause", "pose",
                "predicted", "picks", "trials");
  o << line;
  for (const BreakdownCell& c : b.cells) {
    std::string ids;
    for (size_t k = 0; k < c.trials.size() && k < 8; ++k)
      ids += (k ? " " : "") + std::to_string(c.trials[k]);
    if (c.trials.size() > 8) ids += " …";
    std::snprintf(line, sizeof line, "%-13s %-22s %-8s %-10s %6zu  %s\n",
                  c.result ? std::string(core::PickResultName(*c.result)).c_str() : "unknown",
                  std::string(core::PickCauseName(c.cause)).c_str(),
                  std::string(PoseClassName(c.pose)).c_str(),
                  std::string(PredictionName(c.predicted_success)).c_str(), c.trials.size(),
                  ids.c_str());
    o << line;
  }
  return o.str();
}

render::BarChart FailuresByCauseChart(const FailureBreakdown& b) {
  render::BarChart chart;
  chart.title = "failures by first cause";
  render::BarSeries right{"pose right", {}, {0.35f, 0.62f, 0.95f, 1}};
  render::BarSeries off{"pose off", {}, {0.95f, 0.55f, 0.20f, 1}};
  render::BarSeries unknown{"pose unknown", {}, {0.6f, 0.6f, 0.6f, 1}};
  for (const auto& [cause, trials] : b.failures_by_cause) {
    chart.labels.emplace_back(core::PickCauseName(cause));
    double n[3] = {0, 0, 0};
    for (const PickRow& r : b.picks)
      if (!r.success && r.cause == cause) n[static_cast<int>(r.pose)] += 1;
    right.values.push_back(n[static_cast<int>(PoseClass::kRight)]);
    off.values.push_back(n[static_cast<int>(PoseClass::kOff)]);
    unknown.values.push_back(n[static_cast<int>(PoseClass::kUnknown)]);
  }
  chart.series = {right, off, unknown};
  return chart;
}

nlohmann::ordered_json PickJson(const storage::PickRecord& p) {
  auto opt = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  nlohmann::ordered_json j;
  j["result"] = p.result ? std::string(core::PickResultName(*p.result)) : "unknown";
  j["cause"] = core::PickCauseName(p.cause);
  j["cause_text"] = p.cause_text;
  j["target_push"] = opt(p.target_push);
  j["slip"] = opt(p.slip);
  j["slip_angle"] = opt(p.slip_angle);
  j["lost_phase"] =
      p.lost_phase ? nlohmann::json(core::PickPhaseName(*p.lost_phase)) : nlohmann::json(nullptr);
  j["lost_slip"] = opt(p.lost_slip);
  j["hand_force"] = opt(p.hand_force);
  j["approach_shortfall"] = opt(p.approach_shortfall);
  j["stop_phase"] =
      p.stop_phase ? nlohmann::json(core::PickPhaseName(*p.stop_phase)) : nlohmann::json(nullptr);
  j["held_part"] = opt(p.held_part);
  j["target_part"] = opt(p.target_part);
  j["cell_digest"] =
      p.cell_digest.empty() ? nlohmann::json(nullptr) : nlohmann::json(p.cell_digest);
  return j;
}

}  // namespace binpick::app
