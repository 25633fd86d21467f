#include "core/evaluation.h"

#include <algorithm>
#include <cmath>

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

RateInterval WilsonInterval(int k, int n, double z) {
  BINPICK_THROW_UNLESS(n >= 0 && k >= 0 && k <= n,
                       "WilsonInterval: " << k << " successes in " << n << " trials");
  BINPICK_THROW_UNLESS(z > 0 && std::isfinite(z), "WilsonInterval: z = " << z);
  if (n == 0) return {0, 1};
  const double nn = n, p = k / nn, z2 = z * z;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z / (1 + z2 / nn) * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  // k = 0 and k = n have exact bounds; clamp the rest against rounding
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

ProportionComparison CompareProportions(int k1, int n1, int k2, int n2) {
  BINPICK_THROW_UNLESS(
      n1 >= 0 && k1 >= 0 && k1 <= n1 && n2 >= 0 && k2 >= 0 && k2 <= n2,
      "CompareProportions: " << k1 << " of " << n1 << " against " << k2 << " of " << n2);
  ProportionComparison c;
  if (n1 == 0 || n2 == 0) return c;
  c.difference = double(k1) / n1 - double(k2) / n2;
  const double pooled = double(k1 + k2) / (n1 + n2);
  const double se = std::sqrt(pooled * (1 - pooled) * (1.0 / n1 + 1.0 / n2));
  if (se == 0) return c;
  c.z = c.difference / se;
  c.p_value = std::erfc(std::abs(c.z) / std::sqrt(2.0));
  return c;
}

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

CrossValidationResult CrossValidate(const Dataset& data, int k, uint64_t seed, const Trainer& train,
                                    const std::function<void(int)>& on_fold) {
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

std::optional<double> OperatingPoint::precision() const {
  if (predicted_success == 0) return std::nullopt;
  return double(true_positives) / predicted_success;
}

std::vector<OperatingPoint> PrecisionRecallCurve(std::span<const double> scores,
                                                 std::span<const int> labels) {
  BINPICK_THROW_UNLESS(
      scores.size() == labels.size(),
      "PrecisionRecallCurve: " << scores.size() << " scores for " << labels.size() << " labels");
  std::vector<std::size_t> order(scores.size());
  int positives = 0;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    BINPICK_THROW_UNLESS(std::isfinite(scores[i]), "score " << i << " is " << scores[i]);
    BINPICK_THROW_UNLESS(labels[i] == 1 || labels[i] == -1,
                         "label " << i << " is " << labels[i] << ", not +1 or -1");
    order[i] = i;
    positives += labels[i] > 0;
  }
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
  std::vector<OperatingPoint> curve;
  OperatingPoint p;
  p.total = static_cast<int>(scores.size());
  p.positives = positives;
  for (std::size_t k = 0; k < order.size(); ++k) {
    ++p.predicted_success;
    p.true_positives += labels[order[k]] > 0;
    const double s = scores[order[k]];
    if (k + 1 < order.size() && scores[order[k + 1]] == s) continue;  // ties move together
    p.threshold = k + 1 < order.size() ? s + (scores[order[k + 1]] - s) / 2 : s;
    p.lowest_score = s;
    curve.push_back(p);
  }
  return curve;
}

std::vector<OperatingPoint> PrecisionRecallCurve(const CrossValidationResult& cv,
                                                 std::span<const int> labels) {
  std::vector<double> scores;
  scores.reserve(cv.out_of_fold.size());
  for (const Prediction& p : cv.out_of_fold) scores.push_back(p.score);
  return PrecisionRecallCurve(scores, labels);
}

std::optional<OperatingPoint> PointForPrecision(std::span<const OperatingPoint> curve,
                                                double target, int min_predicted) {
  BINPICK_THROW_UNLESS(target > 0 && target <= 1,
                       "target precision " << target << " is outside (0, 1]");
  std::optional<OperatingPoint> best;
  for (const OperatingPoint& p : curve) {
    const auto precision = p.precision();
    if (!precision || *precision < target || p.predicted_success < min_predicted) continue;
    if (!best || p.predicted_success > best->predicted_success) best = p;
  }
  return best;
}

ConfusionMatrix ConfusionAt(const CrossValidationResult& cv, std::span<const int> labels,
                            double threshold) {
  BINPICK_THROW_UNLESS(cv.out_of_fold.size() == labels.size(),
                       "ConfusionAt: " << cv.out_of_fold.size() << " predictions for "
                                       << labels.size() << " labels");
  ConfusionMatrix cm;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    cm.Add(labels[i], cv.out_of_fold[i].score >= threshold ? 1 : -1);
  }
  return cm;
}

}  // namespace binpick::core
