#pragma once
/// @file
/// Gradient-boosted trees on the b_y·b_z histogram f_r, beyond the paper: trained by Debian's
/// XGBoost (libxgboost-dev; binary logistic loss, exact greedy splits, one thread, seeded), then
/// kept and evaluated as plain trees here, so a model needs no XGBoost to predict and is safe
/// to call from several threads. The score is the predicted success probability
/// σ(Σ trees' leaf values); success iff it reaches the decision threshold (default 0.5).

#include <cstdint>
#include <memory>
#include <vector>

#include "core/discriminator.h"

namespace binpick::core {

/// Hyper-parameters of the boosted trees (XGBoost's names in parentheses).
struct BoostParams {
  int rounds = 200;             ///< trees, one a boosting round
  int max_depth = 3;            ///< (max_depth)
  double learning_rate = 0.1;   ///< shrinkage of each tree (eta)
  double subsample = 0.8;       ///< fraction of the training set per round (subsample)
  double min_child_weight = 1;  ///< smallest hessian sum of a child (min_child_weight)
  double l2 = 1;                ///< L2 penalty on leaf values (lambda)
  uint64_t seed = 1;            ///< (seed)
  /// @throws std::invalid_argument naming the first bad value.
  void Validate() const;
};

/// One node of a boosted tree, indexed as XGBoost numbers them; a leaf has feature == -1.
struct BoostNode {
  int32_t feature = -1;  ///< split feature, -1 for a leaf
  float split = 0;       ///< go to `yes` iff float(x[feature]) < split (XGBoost's rule)
  int32_t yes = -1;
  int32_t no = -1;
  double leaf = 0;  ///< a leaf's value (a log-odds increment)
};

/// A trained ensemble of boosted trees.
class BoostedTrees final : public Discriminator {
 public:
  /// @throws std::invalid_argument for a tree whose children do not point forward inside it.
  BoostedTrees(FeatureLayout layout, BoostParams params, int input_dim,
               std::vector<std::vector<BoostNode>> trees);

  ModelKind kind() const override { return ModelKind::kBoostedTrees; }
  const FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return input_dim_; }
  Prediction PredictVector(const Eigen::VectorXd& x) const override;
  std::vector<uint8_t> Serialize() const override;

  const BoostParams& params() const { return params_; }
  const std::vector<std::vector<BoostNode>>& trees() const { return trees_; }

  /// Reads the payload written by Serialize (after the envelope). @throws ModelFormatError.
  static std::unique_ptr<BoostedTrees> FromPayload(std::span<const uint8_t> payload);

 private:
  FeatureLayout layout_;
  BoostParams params_;
  int input_dim_ = 0;
  std::vector<std::vector<BoostNode>> trees_;
};

/// Trains boosted trees on `data` (kind must be kBoostedTrees) with XGBoost. Deterministic in
/// data and params.
/// @throws std::invalid_argument for bad data (see Dataset::ValidateForTraining) or params;
///   std::runtime_error with XGBoost's message when it fails.
std::unique_ptr<BoostedTrees> TrainBoostedTrees(const Dataset& data, const BoostParams& params);

}  // namespace binpick::core
