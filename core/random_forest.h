#pragma once
/// @file
/// The random forest of paper IV-B on the b_y·b_z histogram f_r, written here because no
/// Debian library grows trees exactly as the paper does (see docs/learning.md): N trees, each
/// on a random subset of 70 % of the training set drawn without replacement, Gini splits,
/// maximum depth t_k; a tree answers the success fraction of the leaf reached and the forest
/// the mean over trees; success iff the mean is >= 0.5.

#include <cstdint>
#include <memory>
#include <vector>

#include "core/discriminator.h"

namespace binpick::core {

/// Hyper-parameters of the random forest (paper VI defaults).
struct ForestParams {
  int num_trees = 200;        ///< N
  int max_depth = 5;          ///< t_k: a root-only tree has depth 0
  double subsample = 0.7;     ///< fraction of the training set per tree, without replacement
  int min_samples_split = 2;  ///< a node with fewer samples is a leaf
  /// Features tried at each split: 0 means all (the paper's description); k > 0 draws k
  /// features per node without replacement (Breiman's variant).
  int features_per_split = 0;
  uint64_t seed = 1;  ///< all randomness of training derives from this
  /// @throws std::invalid_argument naming the first bad value.
  void Validate() const;
};

/// One node of a tree, stored in pre-order; a leaf has feature == -1.
struct TreeNode {
  int32_t feature = -1;  ///< split feature, -1 for a leaf
  double threshold = 0;  ///< go left iff x[feature] <= threshold
  int32_t left = -1;     ///< child indices in the tree's node vector
  int32_t right = -1;
  double value = 0;    ///< success fraction of the training samples that reached the node
  uint32_t count = 0;  ///< number of those samples
};

/// A trained forest.
class RandomForest final : public Discriminator {
 public:
  RandomForest(FeatureLayout layout, ForestParams params, int input_dim,
               std::vector<std::vector<TreeNode>> trees);

  ModelKind kind() const override { return ModelKind::kRandomForest; }
  const FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return input_dim_; }
  Prediction PredictVector(const Eigen::VectorXd& x) const override;
  std::vector<uint8_t> Serialize() const override;

  const ForestParams& params() const { return params_; }
  const std::vector<std::vector<TreeNode>>& trees() const { return trees_; }

  /// Reads the payload written by Serialize (after the envelope). @throws ModelFormatError.
  static std::unique_ptr<RandomForest> FromPayload(std::span<const uint8_t> payload);

 private:
  // inference layout: every tree breadth-first in one array, the two children of a node
  // adjacent (right = left + 1). A leaf points to itself with an infinite threshold, so a
  // walk of exactly `depth_` steps ends on the leaf of every tree and many trees can be
  // walked side by side without branches.
  struct FlatNode {
    double threshold;
    int32_t feature;
    int32_t left;
  };

  FeatureLayout layout_;
  ForestParams params_;
  int input_dim_ = 0;
  std::vector<std::vector<TreeNode>> trees_;
  std::vector<FlatNode> flat_;
  std::vector<double> leaf_value_;  // per flat node: the success fraction where it is a leaf
  std::vector<int32_t> roots_;
  int depth_ = 0;  // the deepest leaf of the forest
};

/// Trains a forest on `data` (kind must be kRandomForest). Deterministic in data and
/// params.seed.
/// @throws std::invalid_argument for bad data (see Dataset::ValidateForTraining) or params.
std::unique_ptr<RandomForest> TrainRandomForest(const Dataset& data, const ForestParams& params);

}  // namespace binpick::core
