#pragma once
/// @file
/// Evaluation in the paper's form (Tables I and II) and stratified k-fold cross-validation.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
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
CrossValidationResult CrossValidate(const Dataset& data, int k, uint64_t seed,
                                    const Trainer& train,
                                    const std::function<void(int)>& on_fold = {});

}  // namespace binpick::core
