// binpick operating-point: a model's decision threshold set on the picks it chose itself.
//
// Cross-validation on training-mode picks estimates a model's precision on grasps chosen by
// the stability index; in discriminator mode the model chooses the grasp it scores highest,
// a sample of other grasps (more often an empty swept volume). The picks a model chose in
// discriminator mode are the sample its precision there is measured on, so their scores and
// outcomes are where its threshold is set (docs/learning.md#operating-points).
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/workflows/learning.h"
#include "app/workflows/stores.h"
#include "core/evaluation.h"

namespace binpick::app {

namespace {

struct OperatingPointOptions {
  std::string store;
  int64_t model = 0;
  double target_precision = 0.95;
  int min_picks = kMinOperatingPointSupport;
  bool json = false;
};

// the executed, labelled picks `model` chose: their scores at the choice and their labels
struct ChosenPicks {
  std::vector<double> scores;
  std::vector<int> labels;
};

ChosenPicks PicksChosenBy(const storage::Store& store, int64_t model) {
  ChosenPicks out;
  for (const storage::TrialSummary& row : store.ListTrials({})) {
    if (row.chosen_by != model || row.label == storage::Label::kUnlabelled) continue;
    const auto t = store.LoadTrial(row.id, false);
    if (!t || t->status != storage::TrialStatus::kExecuted || !t->chosen_candidate) continue;
    const storage::CandidateRecord& c = t->candidates.at(static_cast<size_t>(*t->chosen_candidate));
    if (!c.prediction) continue;
    out.scores.push_back(c.prediction->score);
    out.labels.push_back(row.label == storage::Label::kSuccess ? 1 : -1);
  }
  return out;
}

void RunOperatingPoint(const OperatingPointOptions& o) {
  if (!(o.target_precision > 0 && o.target_precision <= 1)) {
    throw std::invalid_argument("--target-precision " + std::to_string(o.target_precision) +
                                ": must be in (0, 1]");
  }
  if (o.min_picks < 1) {
    throw std::invalid_argument("--min-picks " + std::to_string(o.min_picks) +
                                ": must be at least 1");
  }
  auto store = OpenStore(o.store);
  const auto model = LoadStoredModel(*store, o.model);  // refuses an unknown id by name
  const storage::ModelRecord record = *store->LoadModel(o.model);
  const ChosenPicks picks = PicksChosenBy(*store, o.model);
  if (picks.scores.empty()) {
    throw std::runtime_error("model " + std::to_string(o.model) + " chose no executed, labelled " +
                             "pick in " + storage::ShownLocation(o.store) +
                             ": run `binpick pick` with it first");
  }
  const std::vector<core::OperatingPoint> curve =
      core::PrecisionRecallCurve(picks.scores, picks.labels);
  const std::optional<core::OperatingPoint> point =
      core::PointForPrecision(curve, o.target_precision, o.min_picks);
  int wins = 0;
  for (const int y : picks.labels) wins += y > 0 ? 1 : 0;
  const int n = static_cast<int>(picks.labels.size());
  if (!point) {
    std::ostringstream s;
    s << "no threshold reaches precision " << o.target_precision << " on the " << n
      << " picks model " << o.model << " chose with at least " << o.min_picks
      << " of them kept (all " << n << ": " << RateText(wins, n) << ")";
    throw std::runtime_error(s.str());
  }
  // the copy keeps the model's training set and provenance; what changes is its threshold
  storage::ModelRecord copy = record;
  copy.created_at.clear();  // now
  copy.bytes = model->WithThreshold(point->threshold)->Serialize();
  nlohmann::ordered_json cv = nlohmann::json::parse(record.cv_json);
  cv["threshold"] = point->threshold;
  cv.erase("target_precision");
  // the cross-validation's confusion at the new threshold, read off its stored curve
  cv.erase("confusion");
  if (const auto at = PointAt(StoredCurve(record.cv_json), point->threshold)) {
    core::ConfusionMatrix cm;
    cm.succeeded_identified_success = at->true_positives;
    cm.failed_identified_success = at->predicted_success - at->true_positives;
    cm.succeeded_identified_failure = at->positives - at->true_positives;
    cm.failed_identified_failure = at->total - at->positives - cm.failed_identified_success;
    cv["confusion"] = nlohmann::json::parse(ConfusionJson(cm));
  }
  cv["operating_point"] = {{"on_picks_of_model", o.model},
                           {"target_precision", o.target_precision},
                           {"picks", n},
                           {"successes", wins},
                           {"kept", point->predicted_success},
                           {"kept_successes", point->true_positives}};
  copy.cv_json = cv.dump();
  copy.notes =
      "model " + std::to_string(o.model) + " with its operating point set on its own picks";
  const int64_t id = store->AddModel(copy, store->TrainingSet(o.model));
  if (o.json) {
    nlohmann::ordered_json j;
    j["model"] = id;
    j["from_model"] = o.model;
    j["threshold"] = point->threshold;
    j["picks"] = n;
    j["successes"] = wins;
    j["kept"] = point->predicted_success;
    j["kept_successes"] = point->true_positives;
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "model " << o.model << " chose " << n << " picks in "
            << storage::ShownLocation(o.store) << ": " << RateText(wins, n) << " succeeded\n";
  std::cout << "  at threshold " << point->threshold << " it keeps "
            << RateText(point->predicted_success, n) << " of them, of which "
            << RateText(point->true_positives, point->predicted_success) << " succeeded\n";
  std::cout << "stored as model " << id << " (model " << o.model << " with that threshold)\n";
}

}  // namespace

void RegisterOperatingPointCommand(CLI::App& app) {
  auto o = std::make_shared<OperatingPointOptions>();
  CLI::App* c = app.add_subcommand(
      "operating-point",
      "Set a model's decision threshold on the discriminator-mode picks it chose itself: the "
      "lowest that keeps --target-precision of them successful; stored as a new model");
  c->add_option("store", o->store, "Store: a file or a postgresql:// URL")->required();
  c->add_option("--model", o->model, "The model whose picks (pick --model) set its threshold")
      ->required();
  c->add_option("--target-precision", o->target_precision,
                "Precision to reach among the picks kept, in (0, 1]")
      ->capture_default_str();
  c->add_option("--min-picks", o->min_picks, "Picks the threshold must keep at least")
      ->capture_default_str();
  c->add_flag("--json", o->json, "Print the result as JSON");
  c->callback([o] { RunOperatingPoint(*o); });
}

}  // namespace binpick::app
