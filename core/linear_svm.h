#pragma once
/// @file
/// The linear SVM of paper IV-B on f_s = (Σh, Σd), trained with liblinear (L2-regularised
/// squared-hinge loss, primal trust-region Newton solver: deterministic, no random permutation).

#include <memory>

#include "core/discriminator.h"

namespace binpick::core {

/// Hyper-parameters of the linear SVM.
struct SvmParams {
  double c = 1.0;               ///< liblinear's C (inverse regularisation), > 0
  double weight_success = 1.0;  ///< class weight multiplying C for +1 samples, > 0
  double weight_failure = 1.0;  ///< class weight multiplying C for −1 samples, > 0
  double tolerance = 1e-4;      ///< liblinear's stopping tolerance eps, > 0
  /// @throws std::invalid_argument naming the first bad value.
  void Validate() const;
};

/// A trained linear SVM: standardise x with the stored mean and scale, then
/// score = w · x̂ + b; success iff score > 0.
class LinearSvm final : public Discriminator {
 public:
  LinearSvm(FeatureLayout layout, SvmParams params, Eigen::VectorXd mean, Eigen::VectorXd scale,
            Eigen::VectorXd w, double b);

  ModelKind kind() const override { return ModelKind::kLinearSvm; }
  const FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return static_cast<int>(w_.size()); }
  Prediction PredictVector(const Eigen::VectorXd& x) const override;
  std::vector<uint8_t> Serialize() const override;

  const SvmParams& params() const { return params_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& scale() const { return scale_; }
  /// Weights on standardised features.
  const Eigen::VectorXd& w() const { return w_; }
  double b() const { return b_; }
  /// The decision boundary in raw feature units: a · x + c = 0 with a = w / scale and
  /// c = b − Σ w·mean/scale (for drawing the line in the (Σh, Σd) plane).
  std::pair<Eigen::VectorXd, double> RawHyperplane() const;

  /// Reads the payload written by Serialize (after the envelope). @throws ModelFormatError.
  static std::unique_ptr<LinearSvm> FromPayload(std::span<const uint8_t> payload);

 private:
  FeatureLayout layout_;
  SvmParams params_;
  Eigen::VectorXd mean_;
  Eigen::VectorXd scale_;
  Eigen::VectorXd w_;
  double b_ = 0;
};

/// Trains a linear SVM on `data` (kind must be kLinearSvm).
/// @throws std::invalid_argument for bad data (see Dataset::ValidateForTraining) or params.
std::unique_ptr<LinearSvm> TrainLinearSvm(const Dataset& data, const SvmParams& params);

}  // namespace binpick::core
