#pragma once
/// @file
/// The discriminators of paper IV-B behind one interface, the labelled data they learn from,
/// and the versioned model format (docs/formats.md). Labels: +1 success, −1 failure.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/enum_names.h"
#include "core/features.h"
#include "core/grasp_success.h"

namespace binpick::core {

/// Which learner a model is. The numbers are part of the model format.
enum class ModelKind : uint32_t {
  kLinearSvm = 1,     ///< linear SVM on f_s = (Σh, Σd)
  kRandomForest = 2,  ///< random forest on the b_y·b_z histogram f_r
  kBoostedTrees = 3,  ///< gradient-boosted trees on the histogram f_r (beyond the paper)
};

/// The kinds' names: "svm", "rf", "gbt".
inline constexpr EnumNames<ModelKind, 3> kModelKindNames{{{{ModelKind::kLinearSvm, "svm"},
                                                           {ModelKind::kRandomForest, "rf"},
                                                           {ModelKind::kBoostedTrees, "gbt"}}}};
/// "svm", "rf" or "gbt".
std::string_view ModelKindName(ModelKind kind);
/// The kind named "svm", "rf" or "gbt"; nullopt for anything else.
std::optional<ModelKind> ParseModelKind(std::string_view name);

/// The input vector of `kind` for `f`: (Σh, Σd) [m] for the SVM, the histogram counts for the
/// tree learners; then f.extra (an extra feature set's counts) for either.
Eigen::VectorXd FeatureVector(ModelKind kind, const SweptVolumeFeatures& f);

/// The histogram layout a model was trained on: a model refuses features of another layout.
struct FeatureLayout {
  int bins_y = 5;
  int bins_z = 5;
  double bin_width_y = 0.01;  ///< [m]
  double bin_width_z = 0.01;  ///< [m]
  static FeatureLayout Of(const FeatureConfig& c) {
    return {c.bins_y, c.bins_z, c.bin_width_y, c.bin_width_z};
  }
  /// `base` (the default extractor settings) with this histogram layout.
  FeatureConfig Config(FeatureConfig base = {}) const {
    base.bins_y = bins_y;
    base.bins_z = bins_z;
    base.bin_width_y = bin_width_y;
    base.bin_width_z = bin_width_z;
    return base;
  }
  bool operator==(const FeatureLayout&) const = default;
};

/// The input dimension of `kind` on `layout`, with the counts `extra` adds (none for the
/// paper's features) and, with `grasp_record`, the grasp's rate last.
/// @throws std::invalid_argument for an extra set that replaces the histogram (see
///   AppendsToPaperHistogram).
int InputDimension(ModelKind kind, const FeatureLayout& layout, std::optional<ExtraFeatures> extra,
                   bool grasp_record = false);

/// Labelled samples for one model kind: row i of x is sample i, y[i] is +1 or −1.
struct Dataset {
  ModelKind kind = ModelKind::kLinearSvm;
  FeatureLayout layout;
  /// The extra feature set whose counts follow the paper's in each row (none: the paper's).
  std::optional<ExtraFeatures> extra;
  /// With a grasp record, each row's last column is its grasp's rate out of fold
  /// (OutOfFoldGraspRates) and this is the record of every row, which the model keeps.
  std::optional<GraspSuccessRecord> grasp_record;
  Eigen::MatrixXd x;
  std::vector<int> y;

  int size() const { return static_cast<int>(y.size()); }
  /// Counts of +1 and −1 labels.
  std::pair<int, int> ClassCounts() const;
  /// The rows listed in `rows`, in that order.
  Dataset Subset(std::span<const int> rows) const;
  /// Checks what training needs: samples present, x.rows() == y.size(), the kind's input
  /// dimension, labels ±1, both classes present, every value finite.
  /// @throws std::invalid_argument naming the problem (row and column of a bad value).
  void ValidateForTraining() const;
};

/// How a dataset's rows read their grasp's record (`binpick train --grasp-record`).
struct GraspSuccessOptions {
  int folds = 5;           ///< the out-of-fold split of the training rows' own rates
  uint64_t seed = 0;       ///< deals the rows into those folds
  double prior_picks = 4;  ///< GraspSuccessRecord::prior_picks
};

/// The dataset of `kind` built from per-trial features and labels (+1 / −1), with `extra`'s
/// counts (each row's SweptVolumeFeatures::extra) after the paper's and, with `grasp_record`,
/// each row's grasp rate (from SweptVolumeFeatures::grasp) last.
/// @throws std::invalid_argument if the sizes differ, a label is not ±1, a histogram's size
///   does not match `layout`, a row's extra counts do not match `extra`, or (with a grasp
///   record) there are fewer rows than folds.
Dataset MakeDataset(ModelKind kind, const FeatureLayout& layout,
                    std::span<const SweptVolumeFeatures> features, std::span<const int> labels,
                    std::optional<ExtraFeatures> extra = std::nullopt,
                    std::optional<GraspSuccessOptions> grasp_record = std::nullopt);

class Discriminator;
/// The dataset `model` reads for these features and labels: its kind, layout and extra set,
/// and, for a model with a grasp record, each row's grasp rate from the model's own record
/// (what Discriminator::Predict reads), not out of fold. For evaluating a trained model.
/// @throws std::invalid_argument as MakeDataset.
Dataset MakeDatasetFor(const Discriminator& model, std::span<const SweptVolumeFeatures> features,
                       std::span<const int> labels);

/// A discriminator's verdict on one grasp.
struct Prediction {
  bool success = false;  ///< predicted to succeed: score >= the model's decision threshold
  /// SVM: the signed decision value; RF: the mean over trees of the leaf success fraction, in
  /// [0, 1]; GBT: the predicted success probability. Higher is likelier to succeed.
  double score = 0;
};

/// The decision threshold of a model of `kind` not set otherwise: 0 for the SVM (its
/// hyperplane), 0.5 for the forest (its majority vote) and the boosted trees (even odds).
double DefaultThreshold(ModelKind kind);

/// A trained, constant discriminator.
class Discriminator {
 public:
  virtual ~Discriminator() = default;
  virtual ModelKind kind() const = 0;
  /// The histogram layout the model was trained on.
  virtual const FeatureLayout& layout() const = 0;
  /// The extra feature set whose counts the model reads after the paper's features
  /// (SweptVolumeFeatures::extra); nullopt for a model on the paper's features alone.
  std::optional<ExtraFeatures> extra_features() const { return extra_; }
  /// The training set's record of the database's grasps, whose smoothed rate for the
  /// features' grasp the model reads last (SweptVolumeFeatures::grasp); nullopt for a model
  /// without one.
  const std::optional<GraspSuccessRecord>& grasp_record() const { return grasp_record_; }
  /// Dimension of FeatureVector(kind(), ·).
  virtual int input_dim() const = 0;
  /// @throws std::invalid_argument if x has the wrong size or a non-finite entry.
  virtual Prediction PredictVector(const Eigen::VectorXd& x) const = 0;
  /// The model in the binpick model format (docs/formats.md).
  virtual std::vector<uint8_t> Serialize() const = 0;

  /// Predicts from swept-volume features (and, for a model with a grasp record, f.grasp's
  /// rate). @throws std::invalid_argument if the histogram's size does not match the model's
  ///   layout, or f.extra does not hold the counts of the model's extra feature set.
  Prediction Predict(const SweptVolumeFeatures& f) const;

  /// The decision threshold on the score: success is predicted iff score >= threshold.
  double threshold() const { return threshold_; }
  /// This model with decision threshold `t` (an operating point; see
  /// core::PrecisionRecallCurve). @throws std::invalid_argument for a non-finite t.
  std::unique_ptr<Discriminator> WithThreshold(double t) const;

 protected:
  explicit Discriminator(double threshold) : threshold_(threshold) {}
  /// The verdict of `score` at this model's threshold.
  Prediction Verdict(double score) const { return {score >= threshold_, score}; }

 private:
  friend std::unique_ptr<Discriminator> DeserializeModel(std::span<const uint8_t> bytes);
  friend void SetInputs(Discriminator& model, const Dataset& data);
  double threshold_;
  std::optional<ExtraFeatures> extra_;
  std::optional<GraspSuccessRecord> grasp_record_;
};

/// For the trainers: marks a newly trained `model` as reading what `data`'s columns hold (its
/// extra feature set, its grasp record). @throws std::invalid_argument if the model's input
///   dimension does not fit.
void SetInputs(Discriminator& model, const Dataset& data);

/// A model's bytes could not be read: truncated, corrupted, of another version, or not a model.
class ModelFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads a model written by Discriminator::Serialize.
/// @throws ModelFormatError with the reason (bad magic, unsupported version, checksum
///   mismatch, truncated payload, inconsistent contents).
std::unique_ptr<Discriminator> DeserializeModel(std::span<const uint8_t> bytes);

}  // namespace binpick::core
