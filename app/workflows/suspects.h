#pragma once
/// @file
/// The review queue: every labelled trial of a store with a suspect score, the chance that its
/// label is wrong, from two pieces of evidence a real cell has (docs/learning.md#suspect-scores):
/// the out-of-fold probability of the label by a learner trained without the trial, and how
/// close the outcome sensor's reading came to its threshold. The GUI, the report and
/// `binpick suspects` read this one ranking.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "app/workflows/learning.h"
#include "app/workflows/progress.h"
#include "app/workflows/training.h"
#include "core/discriminator.h"
#include "core/pick_analysis.h"
#include "storage/store.h"

namespace binpick::app {

/// How the out-of-fold probabilities are made.
struct SuspectOptions {
  core::ModelKind kind = core::ModelKind::kRandomForest;
  std::optional<core::ExtraFeatures> extra;  ///< the features after the paper's (none: paper)
  int folds = 5;                             ///< stratified K-fold, dealt with params.seed
  TrainingParams params;                     ///< the learner's, and the folds' seed
  double width_tolerance = 0.002;            ///< width_doubt's scale [m]: the gripper's margin
};

/// One labelled trial in the queue, with its evidence.
struct Suspect {
  int64_t trial_id = 0;
  storage::Label label = storage::Label::kUnlabelled;
  /// The out-of-fold probability of success by the learner that did not see the trial (a
  /// forest's vote share, boosted trees' probability, an SVM's score through a Platt sigmoid
  /// fitted to the out-of-fold scores).
  double p_success = 0.5;
  double model_doubt = 0;   ///< 1 − the out-of-fold probability of the label
  double sensor_doubt = 0;  ///< core::SensorDoubt of the sensor's margin and the label
  /// For a label of success: 1 − exp(−z²/2), z the opening read after the lift less the opening
  /// the grasp planned, over the gripper's margin (2 mm): fingers that hold something at another
  /// width than planned hold it elsewhere than planned, or hold something else. 0 otherwise.
  double width_doubt = 0;
  /// 1 − (1 − model_doubt)(1 − sensor_doubt)(1 − width_doubt): the chance that any says the
  /// label is wrong, taking them as independent; 0 for a pick the arm's collision stop ended
  /// (a controller event: its failure is certain). The queue's order, highest first.
  double score = 0;
  storage::SensorRecord sensed;
  std::optional<double> planned_opening;   ///< the executed grasp's grasp_opening [m]
  std::optional<core::PickResult> result;  ///< the cell's account (the simulator's, simulated)
  core::PickCause cause = core::PickCause::kUnknown;
};

/// A ranked queue and how it was made.
struct SuspectQueue {
  std::vector<Suspect> suspects;  ///< highest score first, ties by trial id
  SuspectOptions options;
  int successes = 0, failures = 0;  ///< labels of the trials ranked
  /// The SVM's Platt sigmoid p = 1 / (1 + exp(a·score + b)); (0, 0) for the tree learners.
  double platt_a = 0, platt_b = 0;
};

/// What ranking reads of a store: its labelled trials with features, their sensor records and
/// planned openings, and their results. Read on the store's thread; ranking may run on another.
struct SuspectInputs {
  PreparedTraining prepared;
  std::map<int64_t, std::pair<storage::SensorRecord, std::optional<double>>> sensed;
  std::map<int64_t, std::pair<std::optional<core::PickResult>, core::PickCause>> results;
};
/// @throws std::invalid_argument, naming the counts, for fewer labelled trials than folds, a
/// single class, fewer of a class than folds, or folds < 2.
SuspectInputs ReadSuspectInputs(const storage::Store& store, const SuspectOptions& options);
/// Ranks the trials of `inputs`. `progress` is called on the calling thread after each fold.
SuspectQueue RankSuspects(const SuspectInputs& inputs, const SuspectOptions& options,
                          const ProgressFn& progress = {});
/// Both, on `store`'s labelled trials with features.
SuspectQueue RankSuspects(const storage::Store& store, const SuspectOptions& options,
                          const ProgressFn& progress = {});

/// The Platt sigmoid (a, b) that maximises the likelihood of labels `y` (+1 / −1) under
/// p(success) = 1 / (1 + exp(a·s + b)) for scores `s`, with Platt's smoothed targets
/// (N₊ + 1)/(N₊ + 2) and 1/(N₋ + 2). Newton's method with a backtracking line search.
/// @throws std::invalid_argument for sizes that differ or no samples.
std::pair<double, double> FitPlattSigmoid(const std::vector<double>& s, const std::vector<int>& y);

/// How well an order of the queue finds the wrong labels.
struct FoundCounts {
  int wrong = 0;        ///< wrong labels in the queue
  int queue = 0;        ///< trials in the queue
  int in_top_k = 0;     ///< among the first k, k = wrong
  int in_top_10 = 0;    ///< among the first ceil(queue / 10)
  int top_10_size = 0;  ///< ceil(queue / 10)
};
/// The counts of an order, given whether each of its trials' label is wrong, in that order.
FoundCounts CountFound(const std::vector<bool>& wrong_in_order);

/// The queue's order against three others on the same trials (evaluation, where asked: it
/// reads the simulator's judgement `truth`, Store::TrueOutcomes).
struct OrderComparison {
  FoundCounts suspect;      ///< the suspect score
  FoundCounts model_alone;  ///< model_doubt alone, highest first
  FoundCounts uncertainty;  ///< |p_success − ½| lowest first (the browser's "most uncertain")
  FoundCounts random;       ///< a shuffle seeded with `seed`
};
/// Trials without a judgement count as labelled right.
OrderComparison CompareOrders(const SuspectQueue& queue,
                              const std::map<int64_t, storage::Outcome>& truth, uint64_t seed);

}  // namespace binpick::app
