#pragma once
/// @file
/// A database grasp's own record in a training set (beyond the paper): the paper's features
/// describe the neighbours in the fingers' sweep, not the grasp. Some grasps of a part's
/// database fail wherever the part lies (a grip on a flange the part slips out of) while their
/// swept volume is always empty; a model with a grasp record reads the grasp's smoothed
/// training success rate after its other inputs (`binpick train --grasp-record`).

#include <cstdint>
#include <span>
#include <vector>

namespace binpick::core {

/// How often each grasp of a part's database was executed and succeeded in a training set,
/// and the prior its success rate is smoothed towards.
struct GraspSuccessRecord {
  std::vector<int> picks;      ///< executed picks, by database grasp index
  std::vector<int> successes;  ///< of those, the successes (≤ picks), by database grasp index
  double prior_mean = 0;       ///< the training set's success rate, in [0, 1]
  /// Pseudo-picks at prior_mean that every grasp's rate starts from: a grasp's own picks weigh
  /// k / (k + prior_picks) of its rate.
  double prior_picks = 4;

  /// (successes_g + prior_picks · prior_mean) / (picks_g + prior_picks); prior_mean for a grasp
  /// the record does not hold (an index outside it, or −1: unknown).
  double Rate(int grasp) const;

  /// The record of training rows with database grasp `grasps[i]` (−1: unknown, counted in the
  /// prior only) and label `labels[i]` (+1 success, −1 failure).
  /// @throws std::invalid_argument if the sizes differ, there are no rows, a label is not ±1,
  ///   a grasp index is below −1, or prior_picks is not positive and finite.
  static GraspSuccessRecord Of(std::span<const int> grasps, std::span<const int> labels,
                               double prior_picks = 4);

  /// Checks the invariants above. @throws std::invalid_argument naming the bad value.
  void Validate() const;
  bool operator==(const GraspSuccessRecord&) const = default;
};

/// Each training row's grasp rate as a feature free of its own label: the rows are dealt into
/// `folds` folds (seeded by `seed`), and row i's value is the Rate of its grasp in the record
/// of the other folds' rows. (A row's own label in its value would make the value anti-correlated
/// with the label inside each grasp's rows, which trees learn.)
/// @throws std::invalid_argument as GraspSuccessRecord::Of, or for folds < 2 or above the row
/// count.
std::vector<double> OutOfFoldGraspRates(std::span<const int> grasps, std::span<const int> labels,
                                        int folds, uint64_t seed, double prior_picks = 4);

}  // namespace binpick::core
