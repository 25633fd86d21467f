#pragma once
/// @file
/// Helpers shared by the store commands.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/learning.h"
#include "core/discriminator.h"
#include "storage/store.h"

namespace binpick::app {

/// Opens an existing store. @throws std::runtime_error with the store's reason.
std::unique_ptr<storage::Store> OpenStore(const std::string& path);
/// Opens the store at `path`, creating it when missing; with `replace`, an old store there (and
/// its WAL files) is removed first. @throws std::runtime_error with the store's reason.
std::unique_ptr<storage::Store> OpenOrCreateStore(const std::string& path, bool replace = false);
/// The name recorded with a label change: `by` when set, else $USER, else "unknown".
std::string WhoIs(const std::string& by);
/// A trial filter from the command line's --label, --outcome, --predicted, --source and
/// --model texts (empty: no filter). @throws std::invalid_argument naming a bad value.
storage::TrialFilter MakeFilter(const std::string& label, const std::string& outcome,
                                const std::string& predicted, const std::string& source,
                                int64_t model);
/// The store's model `id` as a discriminator. @throws std::runtime_error for an unknown id or
///   damaged bytes.
std::unique_ptr<core::Discriminator> LoadStoredModel(const storage::Store& store, int64_t id);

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
    std::optional<core::GraspSuccessOptions> grasp_record = std::nullopt);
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
