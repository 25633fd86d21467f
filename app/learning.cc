#include "app/learning.h"

#include <algorithm>
#include <sstream>

namespace binpick::app {

core::Trainer MakeTrainer(core::ModelKind kind, const TrainingParams& params) {
  if (kind == core::ModelKind::kLinearSvm) {
    return [p = params.svm](const core::Dataset& d) -> std::unique_ptr<core::Discriminator> {
      return core::TrainLinearSvm(d, p);
    };
  }
  core::ForestParams fp = params.forest;
  fp.seed = params.seed;
  return [fp](const core::Dataset& d) -> std::unique_ptr<core::Discriminator> {
    return core::TrainRandomForest(d, fp);
  };
}

core::Trainer TrainerLike(const core::Discriminator& model) {
  TrainingParams p;
  if (const auto* svm = dynamic_cast<const core::LinearSvm*>(&model)) p.svm = svm->params();
  if (const auto* rf = dynamic_cast<const core::RandomForest*>(&model)) {
    p.forest = rf->params();
    p.seed = rf->params().seed;
  }
  return MakeTrainer(model.kind(), p);
}

namespace {
int CappedFolds(const core::Dataset& data, int cv_folds) {
  const auto [pos, neg] = data.ClassCounts();
  const int folds = std::min({cv_folds, pos, neg});
  return folds >= 2 ? folds : 0;
}
}  // namespace

int ModelsToTrain(const core::Dataset& data, int cv_folds) {
  return 1 + CappedFolds(data, cv_folds);
}

TrainedModel TrainAndValidate(const core::Dataset& data, const TrainingParams& params,
                              int cv_folds, const std::function<void(int, int)>& progress) {
  const core::Trainer trainer = MakeTrainer(data.kind, params);
  const int folds = CappedFolds(data, cv_folds), total = 1 + folds;
  TrainedModel out;
  out.model = trainer(data);
  out.training = core::Evaluate(*out.model, data);
  if (progress) progress(1, total);
  if (folds >= 2) {
    out.cv = core::CrossValidate(data, folds, params.seed, trainer, [&](int done) {
      if (progress) progress(1 + done, total);
    });
  }
  return out;
}

std::string DescribeModel(const core::Discriminator& model) {
  std::ostringstream s;
  if (const auto* svm = dynamic_cast<const core::LinearSvm*>(&model)) {
    const auto [a, c] = svm->RawHyperplane();
    s << "linear SVM, C = " << svm->params().c << "; boundary " << a[0] << " * sum_h + " << a[1]
      << " * sum_d + " << c << " = 0 (success above 0)";
  } else if (const auto* rf = dynamic_cast<const core::RandomForest*>(&model)) {
    s << "random forest, " << rf->params().num_trees
      << " trees, depth <= " << rf->params().max_depth << ", " << 100 * rf->params().subsample
      << " % subsets, seed " << rf->params().seed;
  }
  return s.str();
}

}  // namespace binpick::app
