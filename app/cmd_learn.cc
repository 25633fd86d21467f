// binpick train / evaluate: the discriminators on a feature CSV.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/learning.h"
#include "storage/file_io.h"
#include "storage/formats.h"

namespace binpick::app {

namespace {

storage::FeatureTable LoadTable(const std::string& path) {
  auto text = storage::ReadTextFile(path);
  if (!text) throw std::runtime_error(text.error());
  try {
    return storage::ParseFeatureCsv(text.value());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

struct TrainOptions {
  std::string kind = "svm";
  std::string data;
  std::string out;
  int cv = 5;
  TrainingParams params;
};

void RunTrain(const TrainOptions& o) {
  const core::ModelKind kind = *core::ParseModelKind(o.kind);
  const storage::FeatureTable table = LoadTable(o.data);
  const core::Dataset data = core::MakeDataset(kind, table.layout, table.rows, table.labels);
  const TrainedModel trained = TrainAndValidate(data, o.params, o.cv);
  auto written = storage::WriteFileAtomic(o.out, trained.model->Serialize());
  if (!written) throw std::runtime_error(written.error());
  const auto [pos, neg] = data.ClassCounts();
  std::cout << "trained " << core::ModelKindName(kind) << " on " << data.size() << " samples ("
            << pos << " success, " << neg << " failure) from " << o.data << "\n";
  std::cout << "  " << DescribeModel(*trained.model) << "\n";
  std::cout << "  training set:\n" << FormatConfusion(trained.training, "    ");
  if (trained.cv) {
    std::cout << "  " << trained.cv->folds << "-fold cross-validation (seed " << o.params.seed
              << "):\n"
              << FormatConfusion(trained.cv->pooled, "    ");
  }
  std::cout << "model written to " << o.out << "\n";
}

struct EvaluateOptions {
  std::string model;
  std::string data;
  int cv = 0;
  uint64_t seed = 1;
  bool json = false;
};

void RunEvaluate(const EvaluateOptions& o) {
  auto bytes = storage::ReadBinaryFile(o.model);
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
  const core::Dataset data =
      core::MakeDataset(model->kind(), table.layout, table.rows, table.labels);
  const core::ConfusionMatrix cm = core::Evaluate(*model, data);
  std::optional<core::CrossValidationResult> cv;
  if (o.cv > 0) {
    cv = core::CrossValidate(data, o.cv, o.seed, TrainerLike(*model));
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["model"] = o.model;
    j["kind"] = core::ModelKindName(model->kind());
    j["data"] = o.data;
    j["samples"] = data.size();
    j["confusion"] = nlohmann::json::parse(ConfusionJson(cm));
    if (cv) {
      j["cross_validation"] = {{"folds", cv->folds},
                               {"seed", o.seed},
                               {"confusion", nlohmann::json::parse(ConfusionJson(cv->pooled))}};
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << core::ModelKindName(model->kind()) << " model " << o.model << " on " << o.data
            << " (" << data.size() << " samples)\n";
  std::cout << "  " << DescribeModel(*model) << "\n" << FormatConfusion(cm, "  ");
  if (cv) {
    std::cout << "  " << cv->folds
              << "-fold cross-validation with the model's hyper-parameters (seed " << o.seed
              << "):\n"
              << FormatConfusion(cv->pooled, "    ");
  }
}

}  // namespace

void RegisterLearnCommands(CLI::App& app) {
  auto t = std::make_shared<TrainOptions>();
  CLI::App* train =
      app.add_subcommand("train", "Train a linear SVM or random forest on a feature CSV");
  train->add_option("--kind", t->kind, "svm (on sum h, sum d) or rf (on the histogram)")
      ->required()
      ->check(CLI::IsMember({"svm", "rf"}));
  train->add_option("--data", t->data, "Feature CSV (docs/formats.md)")->required();
  train->add_option("--out", t->out, "Model file to write")->required();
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
  train->callback([t] { RunTrain(*t); });

  auto e = std::make_shared<EvaluateOptions>();
  CLI::App* eval = app.add_subcommand(
      "evaluate", "Evaluate a model on a feature CSV (confusion matrix in the paper's form)");
  eval->add_option("--model", e->model, "Model file written by 'binpick train'")->required();
  eval->add_option("--data", e->data, "Feature CSV")->required();
  eval->add_option("--cv", e->cv, "Also cross-validate the model's hyper-parameters with K folds")
      ->check(CLI::NonNegativeNumber);
  eval->add_option("--seed", e->seed, "Seed of cross-validation")->capture_default_str();
  eval->add_flag("--json", e->json, "Print JSON");
  eval->callback([e] { RunEvaluate(*e); });
}

}  // namespace binpick::app
