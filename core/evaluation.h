#pragma once
/// @file
/// Evaluation in the paper's form (Tables I and II) and stratified k-fold cross-validation.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/discriminator.h"

namespace binpick::core {

/// Picking succeeded / failed × identified as success / failure (paper Tables I and II).
struct ConfusionMatrix {
  int succeeded_identified_success = 0;  ///< true positives
  int succeeded_identified_failure = 0;  ///< false negatives
  int failed_identified_success = 0;     ///< false positives
  int failed_identified_failure = 0;     ///< true negatives

  /// Counts one trial: `actual` and `predicted` are +1 (success) or −1 (failure).
  /// @throws std::invalid_argument for any other label.
  void Add(int actual, int predicted);
  int total() const {
    return succeeded_identified_success + succeeded_identified_failure + failed_identified_success +
           failed_identified_failure;
  }
  /// Successes among the trials identified as success: the success rate if picking stops
  /// whenever failure is predicted. nullopt when nothing was identified as success.
  std::optional<double> PrecisionOfPredictedSuccess() const;
  /// The paper's "rate of predicting successful cases": correctly identified successes over
  /// all trials. nullopt when empty.
  std::optional<double> RateOfPredictingSuccess() const;
  /// (true positives + true negatives) / total; nullopt when empty.
  std::optional<double> Accuracy() const;
  /// Actual successes over all trials (the picking success rate without stopping).
  std::optional<double> SuccessRate() const;
  bool operator==(const ConfusionMatrix&) const = default;
};

/// A range of rates in [0, 1].
struct RateInterval {
  double lo = 0;
  double hi = 1;
};

/// The normal quantile of a two-sided 95 % interval.
inline constexpr double kZ95 = 1.959963984540054;

/// The Wilson score interval of `k` successes in `n` trials at normal quantile `z` (kZ95: 95 %):
/// unlike the normal approximation it stays within [0, 1] and is not empty at k = 0 or k = n.
/// [0, 1] when n == 0. @throws std::invalid_argument unless 0 <= k <= n and z > 0.
RateInterval WilsonInterval(int k, int n, double z = kZ95);

/// The pooled two-proportion z-test of k1 of n1 against k2 of n2.
struct ProportionComparison {
  double difference = 0;  ///< k1/n1 − k2/n2
  double z = 0;           ///< the difference over its pooled standard error (0 when undefined)
  double p_value = 1;     ///< two-sided; 1 when either sample is empty or all agree
};
/// @throws std::invalid_argument unless 0 <= k <= n for both samples.
ProportionComparison CompareProportions(int k1, int n1, int k2, int n2);

/// The confusion matrix of `model` on `data`.
ConfusionMatrix Evaluate(const Discriminator& model, const Dataset& data);

/// Trains a model on a dataset (for cross-validation).
using Trainer = std::function<std::unique_ptr<Discriminator>(const Dataset&)>;

/// The outcome of cross-validation.
struct CrossValidationResult {
  int folds = 0;
  ConfusionMatrix pooled;  ///< over every out-of-fold prediction
  std::vector<ConfusionMatrix> per_fold;
  std::vector<int> fold_of_sample;  ///< the fold each sample was held out in
  std::vector<Prediction>
      out_of_fold;  ///< each sample's prediction by the model that did not see it
};

/// Stratified k-fold cross-validation: each class is shuffled with `seed` and dealt to the
/// folds in turn, so every fold holds both classes in about the dataset's proportion.
/// @throws std::invalid_argument if k < 2 or k exceeds the smaller class's count, or the
///   dataset is invalid for training.
/// `on_fold`, when given, is called with the number of folds done after each one (1…k), on
/// the calling thread.
CrossValidationResult CrossValidate(const Dataset& data, int k, uint64_t seed, const Trainer& train,
                                    const std::function<void(int)>& on_fold = {});

/// One decision threshold on a model's scores and what it does to a labelled set: success is
/// predicted iff score >= threshold.
struct OperatingPoint {
  double threshold = 0;
  double lowest_score = 0;    ///< the lowest score at or above the threshold
  int predicted_success = 0;  ///< samples at or above the threshold
  int true_positives = 0;     ///< … of which succeeded
  int total = 0;              ///< samples in the set
  int positives = 0;          ///< successes in the set
  /// true_positives / predicted_success; nullopt when nothing is predicted to succeed.
  std::optional<double> precision() const;
  /// predicted_success / total: the share of picks the discriminator lets through.
  double rate() const { return total > 0 ? double(predicted_success) / total : 0; }
  /// true_positives / positives (0 without positives).
  double recall() const { return positives > 0 ? double(true_positives) / positives : 0; }
  bool operator==(const OperatingPoint&) const = default;
};

/// The precision–recall curve of `scores` against `labels` (+1 / −1): one point per distinct
/// score, from the highest threshold down (nothing predicted to succeed is not a point). A
/// point's threshold lies halfway between its score and the next lower one, so that scores
/// near the cut fall as in the set; the last point's threshold is the lowest score.
/// @throws std::invalid_argument if the sizes differ, a label is not ±1 or a score not finite.
std::vector<OperatingPoint> PrecisionRecallCurve(std::span<const double> scores,
                                                 std::span<const int> labels);
/// The curve of a cross-validation's out-of-fold scores against `labels` (the dataset's).
std::vector<OperatingPoint> PrecisionRecallCurve(const CrossValidationResult& cv,
                                                 std::span<const int> labels);

/// The point of `curve` with precision >= `target` that lets the most samples through (the
/// lowest such threshold), among points that let at least `min_predicted` through; nullopt
/// when none reaches it. @throws std::invalid_argument unless 0 < target <= 1.
std::optional<OperatingPoint> PointForPrecision(std::span<const OperatingPoint> curve,
                                                double target, int min_predicted = 1);

/// The pooled confusion matrix of a cross-validation's out-of-fold scores at `threshold`.
ConfusionMatrix ConfusionAt(const CrossValidationResult& cv, std::span<const int> labels,
                            double threshold);

}  // namespace binpick::core
