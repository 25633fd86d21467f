#pragma once
/// @file
/// Training the discriminators on a store's labelled trials and keeping them there with their
/// provenance (the training set's label versions and digest, the parameters, the
/// cross-validation) and their predictions for every trial.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "app/workflows/learning.h"
#include "app/workflows/progress.h"
#include "core/discriminator.h"
#include "storage/formats.h"
#include "storage/store.h"

namespace binpick::app {

/// The labelled trials with features of a store: the dataset and the exact label versions used.
struct StoreDataset {
  storage::FeatureTable table;
  std::vector<storage::TrainingItem> items;
};

/// The labelled trials with features that pass `filter`, with `extra`'s counts recomputed for
/// each (StoredFeatures; trials without an executed grasp to recompute them for are left out).
/// `progress`, when given and `extra` is set, is called on the calling thread after each trial.
StoreDataset LabelledTrials(const storage::Store& store, const storage::TrialFilter& filter,
                            std::optional<core::ExtraFeatures> extra,
                            const ProgressFn& progress = {});

/// A model trained on a store's labelled trials and stored there with its provenance.
struct StoredTraining {
  int64_t model_id = 0;
  TrainedModel trained;
  std::pair<int, int> data_counts;  ///< successes, failures
  std::string digest;
  int predictions = 0;  ///< trials the new model's predictions were stored for
};

/// A training set read from a store, ready to train on another thread.
struct PreparedTraining {
  core::ModelKind kind = core::ModelKind::kLinearSvm;
  core::Dataset data;
  std::vector<storage::TrainingItem> items;  ///< its trials with their label versions
};
/// Reads the training set of `kind`: every labelled trial with features (or those of
/// `only_trials`), with `extra`'s counts recomputed for each (StoredFeatures; trials without
/// an executed grasp to recompute them for are left out).
/// @throws std::invalid_argument for an unusable set (e.g. a single class).
PreparedTraining PrepareTraining(
    const storage::Store& store, core::ModelKind kind,
    const std::optional<std::vector<int64_t>>& only_trials = std::nullopt,
    std::optional<core::ExtraFeatures> extra = std::nullopt,
    std::optional<core::GraspSuccessOptions> grasp_record = std::nullopt,
    const ProgressFn& progress = {});
/// Stores a model trained on `prepared` with its provenance and its predictions for every
/// trial with features.
StoredTraining KeepTraining(storage::Store& store, const PreparedTraining& prepared,
                            const TrainingParams& params, TrainedModel trained);

/// Trains `kind` on every labelled trial with features (or only those of `only_trials`), stores
/// the model with its training set, digest and cross-validation metrics, and stores its
/// predictions for every trial with features.
/// @throws std::invalid_argument for an unusable training set (e.g. a single class).
StoredTraining TrainIntoStore(storage::Store& store, core::ModelKind kind,
                              const TrainingParams& params, int cv_folds,
                              const std::optional<std::vector<int64_t>>& only_trials = std::nullopt,
                              std::optional<core::ExtraFeatures> extra = std::nullopt,
                              std::optional<core::GraspSuccessOptions> grasp_record = std::nullopt);

}  // namespace binpick::app
