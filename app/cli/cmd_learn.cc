// binpick train / evaluate: the discriminators on a store's labelled trials or on a feature CSV.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/learning.h"
#include "app/workflows/stored_features.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "core/file_io.h"
#include "core/numbers.h"
#include "storage/formats.h"

namespace binpick::app {

namespace {

storage::FeatureTable LoadTable(const std::string& path) {
  auto text = core::ReadTextFile(path);
  if (!text) throw std::runtime_error(text.error());
  try {
    return storage::ParseFeatureCsv(text.value());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

struct TrainOptions {
  std::string store;
  std::string kind = "svm";
  std::string data;
  std::string out;
  int cv = 5;
  TrainingParams params;
  std::optional<double> target_precision;
  bool only_training_mode = false;
  std::string features = "paper";
  bool grasp_record = false;
};

// The decision threshold and what it does in cross-validation, as a line.
std::string OperatingPointLine(const TrainedModel& t) {
  std::ostringstream s;
  s << "decision threshold " << t.model->threshold();
  if (t.cv) {
    const core::ConfusionMatrix& cm = t.cv->pooled;
    const int tp = cm.succeeded_identified_success, fp = cm.failed_identified_success;
    s << ": cross-validated precision " << RateText(tp, tp + fp)
      << " picks predicted to succeed; lets through " << RateText(tp + fp, cm.total());
  }
  if (t.target_precision) s << " (set for precision " << *t.target_precision << ")";
  return s.str();
}

// train refuses folds it cannot make, as evaluate --cv does, instead of fewer or none.
void CheckFolds(const core::Dataset& data, int folds) {
  if (folds == 0) return;
  const auto [pos, neg] = data.ClassCounts();
  if (folds < 2 || folds > std::min(pos, neg)) {
    throw std::invalid_argument("--cv " + std::to_string(folds) +
                                ": cross-validation needs 2 or more folds and at most as many as "
                                "the smaller class (" +
                                std::to_string(pos) + " successes, " + std::to_string(neg) +
                                " failures); --cv 0 trains without it");
  }
}

void RunTrainStore(const TrainOptions& o, core::ModelKind kind) {
  auto store = OpenStore(o.store);
  std::optional<std::vector<int64_t>> only;
  if (o.only_training_mode) {  // the trials no model chose
    only.emplace();
    for (const auto& row : store->ListTrials({})) {
      if (!row.chosen_by) only->push_back(row.id);
    }
  }
  std::optional<core::GraspSuccessOptions> record;
  if (o.grasp_record) record = core::GraspSuccessOptions{5, o.params.seed, 4};
  const PreparedTraining prepared =
      PrepareTraining(*store, kind, only, ParseModelFeatures(o.features), record,
                      ProgressBar(o.features + " features"));
  prepared.data.ValidateForTraining();
  CheckFolds(prepared.data, o.cv);
  TrainedModel trained = TrainAndValidate(prepared.data, o.params, o.cv);
  // a target no threshold reaches fails here, before anything is written
  if (o.target_precision) SetOperatingPoint(trained, prepared.data, *o.target_precision);
  const StoredTraining t = KeepTraining(*store, prepared, o.params, std::move(trained));
  const auto [pos, neg] = t.data_counts;
  std::cout << "trained " << core::ModelKindName(kind) << " model " << t.model_id << " on "
            << pos + neg << " labelled trials (" << pos << " success, " << neg << " failure) of "
            << storage::ShownLocation(o.store) << "\n";
  std::cout << "  " << DescribeModel(*t.trained.model) << "\n";
  std::cout << "  " << OperatingPointLine(t.trained) << "\n";
  std::cout << "  training set digest " << t.digest << "\n";
  if (t.trained.cv) {
    std::cout << "  " << t.trained.cv->folds << "-fold cross-validation (seed " << o.params.seed
              << "):\n"
              << FormatConfusion(t.trained.cv->pooled, "    ");
  }
  std::cout << "  predictions stored for " << t.predictions << " trials\n";
}

void RunTrainCsv(const TrainOptions& o, core::ModelKind kind) {
  if (ParseModelFeatures(o.features)) {
    throw CLI::ValidationError("--features",
                               "an extra feature set is recomputed from a STORE's "
                               "clouds; a feature CSV holds the paper's only");
  }
  if (o.grasp_record) {
    throw CLI::ValidationError("--grasp-record",
                               "a grasp's record is read from a STORE's trials; "
                               "a feature CSV names no trial's grasp");
  }
  const storage::FeatureTable table = LoadTable(o.data);
  const core::Dataset data = core::MakeDataset(kind, table.layout, table.rows, table.labels);
  data.ValidateForTraining();
  CheckFolds(data, o.cv);
  TrainedModel trained = TrainAndValidate(data, o.params, o.cv);
  if (o.target_precision) SetOperatingPoint(trained, data, *o.target_precision);
  auto written = core::WriteFileAtomic(o.out, trained.model->Serialize());
  if (!written) throw std::runtime_error(written.error());
  const auto [pos, neg] = data.ClassCounts();
  std::cout << "trained " << core::ModelKindName(kind) << " on " << data.size() << " samples ("
            << pos << " success, " << neg << " failure) from " << o.data << "\n";
  std::cout << "  " << DescribeModel(*trained.model) << "\n";
  std::cout << "  " << OperatingPointLine(trained) << "\n";
  std::cout << "  training set:\n" << FormatConfusion(trained.training, "    ");
  if (trained.cv) {
    std::cout << "  " << trained.cv->folds << "-fold cross-validation (seed " << o.params.seed
              << "):\n"
              << FormatConfusion(trained.cv->pooled, "    ");
  }
  std::cout << "model written to " << o.out << "\n";
}

void RunTrain(const TrainOptions& o) {
  const core::ModelKind kind = *core::ParseModelKind(o.kind);
  if (!o.store.empty()) {
    if (!o.data.empty() || !o.out.empty())
      throw CLI::ValidationError("train", "with a STORE, give no --data or --out");
    RunTrainStore(o, kind);
    return;
  }
  if (o.data.empty() || o.out.empty())
    throw CLI::ValidationError("train", "without a STORE, --data and --out are needed");
  RunTrainCsv(o, kind);
}

struct EvaluateOptions {
  std::string store;
  std::string model;
  std::string data;
  std::string outcome;
  std::string source;
  int cv = 0;
  uint64_t seed = 1;
  bool json = false;
};

void PrintEvaluation(const EvaluateOptions& o, const std::string& model_name,
                     const core::Discriminator& model, const std::string& data_name,
                     const core::Dataset& data) {
  const core::ConfusionMatrix cm = core::Evaluate(model, data);
  std::optional<core::CrossValidationResult> cv;
  if (o.cv > 0) {
    cv = core::CrossValidate(data, o.cv, o.seed, TrainerLike(model));
    cv->pooled = core::ConfusionAt(*cv, data.y, model.threshold());  // at the model's threshold
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["model"] = model_name;
    j["kind"] = core::ModelKindName(model.kind());
    j["data"] = data_name;
    j["samples"] = data.size();
    j["threshold"] = model.threshold();
    j["confusion"] = nlohmann::json::parse(ConfusionJson(cm));
    if (cv) {
      j["cross_validation"] = {{"folds", cv->folds},
                               {"seed", o.seed},
                               {"confusion", nlohmann::json::parse(ConfusionJson(cv->pooled))}};
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << core::ModelKindName(model.kind()) << " model " << model_name << " on " << data_name
            << " (" << data.size() << " samples)\n";
  std::cout << "  " << DescribeModel(model) << ", decision threshold " << model.threshold() << "\n"
            << FormatConfusion(cm, "  ");
  if (cv) {
    std::cout << "  " << cv->folds
              << "-fold cross-validation with the model's hyper-parameters (seed " << o.seed
              << "):\n"
              << FormatConfusion(cv->pooled, "    ");
  }
}

void RunEvaluateStore(const EvaluateOptions& o) {
  auto store = OpenStore(o.store);
  const std::optional<int64_t> id = core::ParseWholeNumber(o.model);
  if (!id)
    throw std::invalid_argument("--model must be a model id of the store, got '" + o.model + "'");
  const auto model = LoadStoredModel(*store, *id);
  const storage::TrialFilter filter = MakeFilter("", o.outcome, "", o.source, 0);
  const auto extra = model->extra_features();
  const StoreDataset d = LabelledTrials(
      *store, filter, extra,
      ProgressBar(std::string(extra ? core::ExtraFeaturesName(*extra) : "paper") + " features"));
  if (d.table.rows.empty())
    throw std::runtime_error("no labelled trials with features match in " + o.store);
  if (!(d.table.layout == model->layout())) {
    throw std::invalid_argument(
        o.store + ": its histogram layout differs from the one the model was trained on");
  }
  const core::Dataset data = core::MakeDatasetFor(*model, d.table.rows, d.table.labels);
  PrintEvaluation(o, std::to_string(*id), *model, o.store + " (labelled trials)", data);
}

void RunEvaluate(const EvaluateOptions& o) {
  if (!o.store.empty()) {
    RunEvaluateStore(o);
    return;
  }
  if (o.data.empty()) throw CLI::ValidationError("evaluate", "without a STORE, --data is needed");
  auto bytes = core::ReadBinaryFile(o.model);
  if (!bytes) throw std::runtime_error(bytes.error());
  std::unique_ptr<core::Discriminator> model;
  try {
    model = core::DeserializeModel(bytes.value());
  } catch (const core::ModelFormatError& e) {
    throw std::runtime_error(o.model + ": " + e.what());
  }
  const storage::FeatureTable table = LoadTable(o.data);
  if (!(table.layout == model->layout())) {
    throw std::invalid_argument(
        o.data + ": its histogram layout differs from the one the model was trained on");
  }
  if (model->grasp_record()) {
    throw std::invalid_argument(o.model + " reads its grasp record, and " + o.data +
                                " names no trial's grasp: evaluate it on a STORE");
  }
  const core::Dataset data =
      core::MakeDataset(model->kind(), table.layout, table.rows, table.labels);
  PrintEvaluation(o, o.model, *model, o.data, data);
}

}  // namespace

void RegisterLearnCommands(CLI::App& app) {
  auto t = std::make_shared<TrainOptions>();
  CLI::App* train = app.add_subcommand("train",
                                       "Train a linear SVM, random forest or boosted trees on a "
                                       "STORE's labelled trials (kept with provenance) or a CSV");
  train->add_option("store", t->store,
                    "Store: a file or a postgresql:// URL (omit to train on --data CSV)");
  train
      ->add_option("--kind", t->kind,
                   "svm (on sum h, sum d), rf (the paper's forest on the histogram) or gbt "
                   "(gradient-boosted trees on the histogram, by XGBoost)")
      ->required()
      ->check(CLI::IsMember({"svm", "rf", "gbt"}));
  train->add_option("--data", t->data, "Feature CSV (docs/formats.md), without a STORE");
  train->add_option("--out", t->out, "Model file to write, without a STORE");
  train->add_option("--seed", t->params.seed, "Seed of the forest and of cross-validation")
      ->capture_default_str();
  train->add_option("--cv", t->cv, "Folds of stratified cross-validation to report (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  train->add_option("--c", t->params.svm.c, "SVM: C")->capture_default_str();
  train
      ->add_option("--weight-success", t->params.svm.weight_success, "SVM: class weight of success")
      ->capture_default_str();
  train
      ->add_option("--weight-failure", t->params.svm.weight_failure, "SVM: class weight of failure")
      ->capture_default_str();
  train->add_option("--trees", t->params.forest.num_trees, "RF: number of trees N")
      ->capture_default_str();
  train->add_option("--depth", t->params.forest.max_depth, "RF: maximum depth t_k")
      ->capture_default_str();
  train->add_option("--subsample", t->params.forest.subsample, "RF: fraction of samples per tree")
      ->capture_default_str();
  train
      ->add_option("--features-per-split", t->params.forest.features_per_split,
                   "RF: features tried per split (0: all, as in the paper)")
      ->capture_default_str();
  train
      ->add_option("--min-samples-split", t->params.forest.min_samples_split,
                   "RF: smallest node that may split")
      ->capture_default_str();
  train
      ->add_option("--target-precision", t->target_precision,
                   "Set the decision threshold to the one that lets the most picks through while "
                   "reaching this precision (success among picks predicted to succeed) in "
                   "cross-validation, among thresholds that let at least 20 picks through; in "
                   "(0, 1]")
      ->check(CLI::Range(std::nextafter(0.0, 1.0), 1.0));
  train
      ->add_option("--features", t->features,
                   "What the model reads: paper (the paper's (sum h, sum d) or histogram), or "
                   "that followed by an extra set's counts, recomputed from each trial's cloud: "
                   "along-width, below-tips or palm (docs/learning.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"paper", "along-width", "below-tips", "palm"}));
  train->add_flag("--grasp-record", t->grasp_record,
                  "STORE: the model also reads the grasp's own record, its smoothed success rate "
                  "among the training trials that executed it (each training trial's own rate "
                  "from the other 5 folds' trials; docs/learning.md)");
  train->add_flag("--only-training-mode", t->only_training_mode,
                  "STORE: train only on trials no model chose (training mode, imported, real); "
                  "the picks a model chose are a sample biased by its own predictions");
  train->add_option("--rounds", t->params.boost.rounds, "GBT: boosting rounds (trees)")
      ->capture_default_str();
  train->add_option("--gbt-depth", t->params.boost.max_depth, "GBT: maximum tree depth")
      ->capture_default_str();
  train->add_option("--learning-rate", t->params.boost.learning_rate, "GBT: shrinkage (eta)")
      ->capture_default_str();
  train
      ->add_option("--gbt-subsample", t->params.boost.subsample,
                   "GBT: fraction of the samples per round")
      ->capture_default_str();
  train->callback([t] { RunTrain(*t); });

  auto e = std::make_shared<EvaluateOptions>();
  CLI::App* eval = app.add_subcommand("evaluate",
                                      "Evaluate a model (confusion matrix in the paper's form) on "
                                      "a STORE's labelled trials or a CSV");
  eval->add_option("store", e->store,
                   "Store: a file or a postgresql:// URL (omit to evaluate on --data CSV)");
  eval->add_option("--model", e->model,
                   "Model id in the STORE, or a model file written by 'binpick train'")
      ->required();
  eval->add_option("--data", e->data, "Feature CSV, without a STORE");
  eval->add_option("--outcome", e->outcome, "STORE: only trials with this outcome");
  eval->add_option("--source", e->source, "STORE: only trials from this source");
  eval->add_option("--cv", e->cv, "Also cross-validate the model's hyper-parameters with K folds")
      ->check(CLI::NonNegativeNumber);
  eval->add_option("--seed", e->seed, "Seed of cross-validation")->capture_default_str();
  eval->add_flag("--json", e->json, "Print JSON");
  eval->callback([e] { RunEvaluate(*e); });
}

}  // namespace binpick::app
