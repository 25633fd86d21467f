#include "app/workflows/training.h"

#include <set>

#include <nlohmann/json.hpp>

#include "app/workflows/stored_features.h"
#include "app/workflows/text.h"

namespace binpick::app {

StoreDataset LabelledTrials(const storage::Store& store, const storage::TrialFilter& filter,
                            std::optional<core::ExtraFeatures> extra, const ProgressFn& progress) {
  StoreDataset d;
  d.table.layout = store.layout();
  StoredFeatures features(store, extra);
  const auto rows = store.ListTrials(filter);
  // recomputing an extra set reads every trial's cloud: say how far it is
  const int total = static_cast<int>(rows.size());
  int done = 0;
  for (const auto& row : rows) {
    if (extra && progress) progress({++done, total, ""});
    if (row.label == storage::Label::kUnlabelled || !row.has_features) continue;
    const auto trial = store.LoadTrial(row.id, false);
    const auto f = features.Of(*trial);
    if (!f) continue;
    d.table.rows.push_back(*f);
    d.table.labels.push_back(trial->label == storage::Label::kSuccess ? 1 : -1);
    d.table.trial_ids.push_back(row.id);
    d.items.push_back({row.id, trial->label_version, trial->label});
  }
  return d;
}

namespace {

std::string ParamsJson(core::ModelKind kind, const TrainingParams& p, const core::Dataset& data) {
  nlohmann::ordered_json j;
  j["seed"] = p.seed;
  j["features"] = data.extra ? std::string(core::ExtraFeaturesName(*data.extra)) : "paper";
  if (data.grasp_record) {
    j["grasp_record"] = {{"grasps", data.grasp_record->picks.size()},
                         {"prior_picks", data.grasp_record->prior_picks},
                         {"folds", 5}};
  }
  if (kind == core::ModelKind::kLinearSvm) {
    j["c"] = p.svm.c;
    j["weight_success"] = p.svm.weight_success;
    j["weight_failure"] = p.svm.weight_failure;
    j["tolerance"] = p.svm.tolerance;
  } else if (kind == core::ModelKind::kBoostedTrees) {
    j["rounds"] = p.boost.rounds;
    j["max_depth"] = p.boost.max_depth;
    j["learning_rate"] = p.boost.learning_rate;
    j["subsample"] = p.boost.subsample;
    j["min_child_weight"] = p.boost.min_child_weight;
    j["l2"] = p.boost.l2;
  } else {
    j["trees"] = p.forest.num_trees;
    j["max_depth"] = p.forest.max_depth;
    j["subsample"] = p.forest.subsample;
    j["min_samples_split"] = p.forest.min_samples_split;
    j["features_per_split"] = p.forest.features_per_split;
  }
  return j.dump();
}

}  // namespace

PreparedTraining PrepareTraining(const storage::Store& store, core::ModelKind kind,
                                 const std::optional<std::vector<int64_t>>& only_trials,
                                 std::optional<core::ExtraFeatures> extra,
                                 std::optional<core::GraspSuccessOptions> grasp_record,
                                 const ProgressFn& progress) {
  StoreDataset d = LabelledTrials(store, {}, extra, progress);
  if (only_trials) {
    const std::set<int64_t> keep(only_trials->begin(), only_trials->end());
    StoreDataset kept;
    kept.table.layout = d.table.layout;
    for (size_t i = 0; i < d.items.size(); ++i) {
      if (!keep.contains(d.items[i].trial_id)) continue;
      kept.table.rows.push_back(d.table.rows[i]);
      kept.table.labels.push_back(d.table.labels[i]);
      kept.table.trial_ids.push_back(d.table.trial_ids[i]);
      kept.items.push_back(d.items[i]);
    }
    d = std::move(kept);
  }
  PreparedTraining p{
      kind,
      core::MakeDataset(kind, d.table.layout, d.table.rows, d.table.labels, extra, grasp_record),
      std::move(d.items)};
  return p;
}

StoredTraining KeepTraining(storage::Store& store, const PreparedTraining& prepared,
                            const TrainingParams& params, TrainedModel trained) {
  StoredTraining out;
  out.trained = std::move(trained);
  out.data_counts = prepared.data.ClassCounts();
  nlohmann::ordered_json cv;
  if (out.trained.cv) {
    cv["folds"] = out.trained.cv->folds;
    cv["seed"] = params.seed;
    cv["confusion"] = nlohmann::json::parse(ConfusionJson(out.trained.cv->pooled));
    cv["pr_curve"] = nlohmann::json::parse(CurveJson(out.trained.curve));
  }
  cv["threshold"] = out.trained.model->threshold();
  if (out.trained.target_precision) cv["target_precision"] = *out.trained.target_precision;
  cv["training_confusion"] = nlohmann::json::parse(ConfusionJson(out.trained.training));
  storage::ModelRecord record;
  record.kind = prepared.kind;
  record.params_json = ParamsJson(prepared.kind, params, prepared.data);
  record.cv_json = cv.dump();
  record.bytes = out.trained.model->Serialize();
  out.model_id = store.AddModel(record, prepared.items);
  out.digest = storage::TrainingSetDigest(prepared.items);
  // the new model's verdict on every trial with features, so listings can filter by it
  std::vector<std::pair<int64_t, core::Prediction>> predictions;
  StoredFeatures features(store, prepared.data.extra);
  for (const auto& row : store.ListTrials({})) {
    if (!row.has_features) continue;
    const auto f = features.Of(row.id);
    if (f) predictions.emplace_back(row.id, out.trained.model->Predict(*f));
  }
  store.AddPredictions(out.model_id, predictions);
  out.predictions = static_cast<int>(predictions.size());
  return out;
}

StoredTraining TrainIntoStore(storage::Store& store, core::ModelKind kind,
                              const TrainingParams& params, int cv_folds,
                              const std::optional<std::vector<int64_t>>& only_trials,
                              std::optional<core::ExtraFeatures> extra,
                              std::optional<core::GraspSuccessOptions> grasp_record) {
  const PreparedTraining prepared = PrepareTraining(store, kind, only_trials, extra, grasp_record);
  return KeepTraining(store, prepared, params, TrainAndValidate(prepared.data, params, cv_folds));
}

}  // namespace binpick::app
