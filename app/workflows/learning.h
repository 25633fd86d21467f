#pragma once
/// @file
/// Training helpers shared by the commands: one set of hyper-parameters for both kinds.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/boosted_trees.h"
#include "core/evaluation.h"
#include "core/linear_svm.h"
#include "core/random_forest.h"

namespace binpick::app {

/// Hyper-parameters of every learner and the seed.
struct TrainingParams {
  core::SvmParams svm;
  core::ForestParams forest;
  core::BoostParams boost;
  uint64_t seed = 1;  ///< the forest's and the boosted trees' seed, and cross-validation's
};

/// A model with its training-set and cross-validation confusion matrices (both at the
/// model's decision threshold) and its cross-validated precision–recall curve.
struct TrainedModel {
  std::unique_ptr<core::Discriminator> model;
  core::ConfusionMatrix training;
  std::optional<core::CrossValidationResult> cv;
  std::vector<core::OperatingPoint> curve;  ///< of the out-of-fold scores; empty without cv
  std::optional<double> target_precision;   ///< what the threshold was set for, if it was
};

/// A trainer for `kind` with `params` (the forest's and the boosted trees' seed is
/// params.seed).
core::Trainer MakeTrainer(core::ModelKind kind, const TrainingParams& params);
/// A trainer with the same kind and hyper-parameters as `model`.
core::Trainer TrainerLike(const core::Discriminator& model);
/// The models TrainAndValidate trains: the final one and one per fold (folds as it caps them).
int ModelsToTrain(const core::Dataset& data, int cv_folds);
/// Trains on all of `data`, and cross-validates with `cv_folds` folds when > 0 (capped at the
/// smaller class's count, and skipped below 2). `progress`, when given, is called on the calling
/// thread with (models trained, ModelsToTrain) after each model.
TrainedModel TrainAndValidate(const core::Dataset& data, const TrainingParams& params, int cv_folds,
                              const std::function<void(int, int)>& progress = {});
/// Picks predicted to succeed a cross-validated operating point must rest on to set a threshold
/// by: 20 of 20 succeeding is a Wilson 95 % interval of [83.9, 100] %; fewer say too little.
inline constexpr int kMinOperatingPointSupport = 20;
/// The points of trained.curve whose threshold the final model (trained on all of `data`) also
/// reaches on at least kMinOperatingPointSupport of its own training picks. The folds' models
/// score differently from the final one: a threshold only they reach would make a model that
/// never predicts success (a linear SVM's highest score is its score for an empty swept volume).
std::vector<core::OperatingPoint> ReachableCurve(const TrainedModel& trained,
                                                 const core::Dataset& data);
/// Sets the model's decision threshold to the cross-validated operating point with precision
/// >= `target` that lets the most picks through (core::PointForPrecision, with at least
/// kMinOperatingPointSupport picks predicted to succeed, on ReachableCurve), and both confusion
/// matrices to that threshold's. `data` is the set the model was trained on.
/// @throws std::invalid_argument without cross-validation or for a target outside (0, 1];
///   std::runtime_error, naming the highest precision reached, when no threshold reaches it.
void SetOperatingPoint(TrainedModel& trained, const core::Dataset& data, double target);
/// Sets the model's decision threshold to `point`'s (a point of trained.curve) and both
/// confusion matrices to that threshold's; clears target_precision. `data` is the set the
/// model was trained on. @throws std::invalid_argument without cross-validation.
void ApplyOperatingPoint(TrainedModel& trained, const core::Dataset& data,
                         const core::OperatingPoint& point);
/// The curve as JSON: {"threshold": [...], "lowest_score": [...], "predicted": [...],
/// "true_positives": [...], "total": n, "positives": p}.
std::string CurveJson(const std::vector<core::OperatingPoint>& curve);
/// The curve a stored model's cv_json holds ("pr_curve"); empty when it has none.
/// @throws nlohmann::json::exception for text that is not JSON.
std::vector<core::OperatingPoint> StoredCurve(const std::string& cv_json);
/// The operating point `threshold` makes on `curve`: the point that lets through exactly the
/// scores at or above it; nullopt when it lets none through.
std::optional<core::OperatingPoint> PointAt(const std::vector<core::OperatingPoint>& curve,
                                            double threshold);
/// One line: kind and hyper-parameters (and the SVM's boundary).
std::string DescribeModel(const core::Discriminator& model);

}  // namespace binpick::app
