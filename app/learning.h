#pragma once
/// @file
/// Training helpers shared by the commands: one set of hyper-parameters for both kinds.

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/evaluation.h"
#include "core/linear_svm.h"
#include "core/random_forest.h"

namespace binpick::app {

/// Hyper-parameters of both learners and the seed.
struct TrainingParams {
  core::SvmParams svm;
  core::ForestParams forest;
  uint64_t seed = 1;
};

/// A model with its training-set and cross-validation confusion matrices.
struct TrainedModel {
  std::unique_ptr<core::Discriminator> model;
  core::ConfusionMatrix training;
  std::optional<core::CrossValidationResult> cv;
};

/// A trainer for `kind` with `params` (the forest's seed is params.seed).
core::Trainer MakeTrainer(core::ModelKind kind, const TrainingParams& params);
/// A trainer with the same kind and hyper-parameters as `model`.
core::Trainer TrainerLike(const core::Discriminator& model);
/// The models TrainAndValidate trains: the final one and one per fold (folds as it caps them).
int ModelsToTrain(const core::Dataset& data, int cv_folds);
/// Trains on all of `data`, and cross-validates with `cv_folds` folds when > 0 (capped at the
/// smaller class's count, and skipped below 2). `progress`, when given, is called on the calling
/// thread with (models trained, ModelsToTrain) after each model.
TrainedModel TrainAndValidate(const core::Dataset& data, const TrainingParams& params,
                              int cv_folds, const std::function<void(int, int)>& progress = {});
/// One line: kind and hyper-parameters (and the SVM's boundary).
std::string DescribeModel(const core::Discriminator& model);

}  // namespace binpick::app
