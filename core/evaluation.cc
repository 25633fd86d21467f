#include "core/evaluation.h"

#include <algorithm>

#include "core/error.h"
#include "core/random.h"

namespace binpick::core {

void ConfusionMatrix::Add(int actual, int predicted) {
  BINPICK_THROW_UNLESS(actual == 1 || actual == -1,
                       "actual label must be +1 or -1, got " << actual);
  BINPICK_THROW_UNLESS(predicted == 1 || predicted == -1,
                       "predicted label must be +1 or -1, got " << predicted);
  if (actual > 0) {
    ++(predicted > 0 ? succeeded_identified_success : succeeded_identified_failure);
  } else {
    ++(predicted > 0 ? failed_identified_success : failed_identified_failure);
  }
}

namespace {
std::optional<double> Ratio(int num, int den) {
  if (den == 0) return std::nullopt;
  return static_cast<double>(num) / den;
}
}  // namespace

std::optional<double> ConfusionMatrix::PrecisionOfPredictedSuccess() const {
  return Ratio(succeeded_identified_success,
               succeeded_identified_success + failed_identified_success);
}
std::optional<double> ConfusionMatrix::RateOfPredictingSuccess() const {
  return Ratio(succeeded_identified_success, total());
}
std::optional<double> ConfusionMatrix::Accuracy() const {
  return Ratio(succeeded_identified_success + failed_identified_failure, total());
}
std::optional<double> ConfusionMatrix::SuccessRate() const {
  return Ratio(succeeded_identified_success + succeeded_identified_failure, total());
}

ConfusionMatrix Evaluate(const Discriminator& model, const Dataset& data) {
  BINPICK_THROW_UNLESS(data.kind == model.kind(), "a " << ModelKindName(model.kind())
                                                       << " model cannot evaluate a "
                                                       << ModelKindName(data.kind) << " dataset");
  BINPICK_THROW_UNLESS(
      data.x.rows() == static_cast<Eigen::Index>(data.y.size()),
      "dataset has " << data.x.rows() << " rows but " << data.y.size() << " labels");
  ConfusionMatrix cm;
  for (int i = 0; i < data.size(); ++i) {
    const Prediction p = model.PredictVector(data.x.row(i).transpose());
    cm.Add(data.y[i], p.success ? 1 : -1);
  }
  return cm;
}

CrossValidationResult CrossValidate(const Dataset& data, int k, uint64_t seed,
                                    const Trainer& train, const std::function<void(int)>& on_fold) {
  data.ValidateForTraining();
  const auto [pos, neg] = data.ClassCounts();
  BINPICK_THROW_UNLESS(k >= 2, "cross-validation needs at least 2 folds, got " << k);
  BINPICK_THROW_UNLESS(k <= std::min(pos, neg), k << " folds need at least " << k
                                                  << " samples of each class; the data has " << pos
                                                  << " successes and " << neg << " failures");
  CrossValidationResult out;
  out.folds = k;
  out.fold_of_sample.assign(data.size(), -1);
  out.out_of_fold.assign(data.size(), {});
  out.per_fold.assign(k, {});
  // deal each class, shuffled, to the folds in turn
  Rng rng(seed);
  int next_fold = 0;
  for (int label : {1, -1}) {
    std::vector<int> rows;
    for (int i = 0; i < data.size(); ++i) {
      if (data.y[i] == label) rows.push_back(i);
    }
    Shuffle(std::span<int>(rows), rng);
    for (int i : rows) {
      out.fold_of_sample[i] = next_fold;
      next_fold = (next_fold + 1) % k;
    }
  }
  for (int fold = 0; fold < k; ++fold) {
    std::vector<int> train_rows;
    std::vector<int> test_rows;
    for (int i = 0; i < data.size(); ++i) {
      (out.fold_of_sample[i] == fold ? test_rows : train_rows).push_back(i);
    }
    const std::unique_ptr<Discriminator> model = train(data.Subset(train_rows));
    BINPICK_DEMAND(model != nullptr);
    for (int i : test_rows) {
      const Prediction p = model->PredictVector(data.x.row(i).transpose());
      out.out_of_fold[i] = p;
      out.per_fold[fold].Add(data.y[i], p.success ? 1 : -1);
      out.pooled.Add(data.y[i], p.success ? 1 : -1);
    }
    if (on_fold) on_fold(fold + 1);
  }
  return out;
}

}  // namespace binpick::core
