#pragma once
/// @file
/// Swept-volume features of a grasp on a cloud (paper IV-B): n, (Σh, Σd) for the linear SVM
/// (eq. 1) and the b_y × b_z histogram of (d, h) for the random forest.

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/cloud_index.h"
#include "core/gripper_model.h"
#include "core/swept_volume.h"
#include "core/target_surface.h"

namespace binpick::core {

/// Constant parameters of the features (paper VI defaults).
struct FeatureConfig {
  int bins_y = 5;             ///< b_y: bins of d
  int bins_z = 5;             ///< b_z: bins of h
  double bin_width_y = 0.01;  ///< w_y [m]
  double bin_width_z = 0.01;  ///< w_z [m]
  double target_distance =
      0.003;  ///< points closer than this to the target's surface are its own [m]

  /// b_y · b_z.
  int histogram_size() const { return bins_y * bins_z; }
  /// The histogram slot of a point: j_z · b_y + j_y with j_y = min(⌊d/w_y⌋, b_y − 1) and
  /// j_z = min(⌊h/w_z⌋, b_z − 1).
  int HistogramIndex(double d, double h) const;
  /// @throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

/// The features of one grasp. Empty volume gives n = 0 and all-zero sums and histogram.
struct SweptVolumeFeatures {
  int n = 0;                   ///< points in the swept volume after target removal
  double sum_h = 0;            ///< Σh over those points [m]
  double sum_d = 0;            ///< Σd over those points [m]
  std::vector<int> histogram;  ///< b_y·b_z point counts, slot j_z · b_y + j_y
  int removed_as_target = 0;   ///< points in the volume that belonged to the target
  /// The counts a model's extra feature set adds after the histogram
  /// (Discriminator::extra_features, AppendedFeatures); empty for the paper's features. Not
  /// stored: recomputed from the trial's cloud where a model needs them.
  std::vector<int> extra;
  /// The grasp's index in the part's grasp database; −1 where unknown. Read only by a model
  /// with a grasp record (Discriminator::grasp_record); not stored with the features.
  int grasp = -1;
};

/// What happened to one cloud point inside the swept volume (for the GUI and tests).
struct ClassifiedPoint {
  uint32_t index = 0;      ///< index in the cloud
  VolumePoint volume;      ///< finger, d and h
  bool is_target = false;  ///< removed as a point of the target
};

/// Accumulates n, Σh, Σd and the histogram of `points` (target points skipped).
SweptVolumeFeatures FeaturesFromPoints(std::span<const ClassifiedPoint> points,
                                       const FeatureConfig& config);

/// Computes features for grasps on one cloud; constant and safe to share between threads.
class FeatureExtractor {
 public:
  /// @throws std::invalid_argument if the gripper or the config is invalid.
  FeatureExtractor(GripperModel gripper, FeatureConfig config);

  /// The features of `grasp` on `cloud`. With `target`, points within
  /// config.target_distance of its surface are removed (and counted). With `points`, every
  /// point found in the volume is appended to it.
  /// @throws std::invalid_argument if the grasp's openings are invalid (see SweptVolume).
  SweptVolumeFeatures Compute(const CloudIndex& cloud, const Grasp& grasp,
                              const TargetInstance* target = nullptr,
                              std::vector<ClassifiedPoint>* points = nullptr) const;

  const GripperModel& gripper() const { return gripper_; }
  const FeatureConfig& config() const { return config_; }

 private:
  GripperModel gripper_;
  FeatureConfig config_;
};

/// Feature sets beyond the paper's, compared with it on the same held-out picks by `binpick
/// learning-curve` (docs/learning.md#features-beyond-the-paper). Each is a vector of point
/// counts of the cloud's non-target points. The paper's features stay the default; the sets that
/// add counts after the paper's histogram (AppendsToPaperHistogram) can also feed a model
/// (`binpick train --features`). The numbers are part of the model format.
enum class ExtraFeatures : uint32_t {
  /// The b_y × b_z histogram of (d, h) with bins spanning the gripper's own volume: d over
  /// [0, (o_p/2 + t)/2] (the widest closing sweep's half width) and h over [0, l + a] (finger
  /// length plus approach distance), instead of the paper's 10 mm bins.
  kFittedBins = 0,
  /// One paper histogram per finger, +y then −y (2 b_y b_z).
  kPerFinger = 1,
  /// The paper's histogram, then the volume's points in 5 equal bins of x across the finger's
  /// width (b_y b_z + 5).
  kAlongWidth = 2,
  /// The paper's histogram, then per finger (+y, −y) the points within 10 mm beyond its tip
  /// at the grasp, over the closing sweep's x–y extent: what the tip will land on
  /// (b_y b_z + 2).
  kBelowTips = 3,
  /// The paper's histogram, then the points in the palm's sweep on the approach (the palm's
  /// box, inflated by the margin, from the approach pose to the grasp): what the palm will
  /// land on, which the fingers' volume does not see (b_y b_z + 1).
  kPalm = 4,
};
/// "fitted-bins", "per-finger", "along-width", "below-tips", "palm".
std::string_view ExtraFeaturesName(ExtraFeatures f);
/// Every extra feature set, in the enum's order.
std::vector<ExtraFeatures> AllExtraFeatures();
/// The length of the set's vector for the paper's layout of `config`.
int ExtraFeaturesSize(ExtraFeatures set, const FeatureConfig& config);

/// The sets that add counts after the paper's histogram (along-width, below-tips, palm), and
/// so can feed a model beside the paper's (Σh, Σd) or histogram.
bool AppendsToPaperHistogram(ExtraFeatures set);
/// How many counts such a set adds. @throws std::invalid_argument for a set that replaces the
///   histogram (fitted-bins, per-finger).
int AppendedFeaturesSize(ExtraFeatures set);
/// The counts `set` adds after the paper's histogram for `grasp`: `points` are the volume's
/// classified points from paper.Compute (along-width bins them; the others count the cloud's
/// non-target points in boxes of their own).
/// @throws std::invalid_argument for a set that replaces the histogram, or a point index
///   outside `points_W`.
std::vector<int> AppendedFeatures(ExtraFeatures set, const FeatureExtractor& paper,
                                  std::span<const Eigen::Vector3f> points_W,
                                  const CloudIndex& cloud, const Grasp& grasp,
                                  const TargetInstance* target,
                                  std::span<const ClassifiedPoint> points);
/// The set named `name` (ExtraFeaturesName); nullopt for any other name.
std::optional<ExtraFeatures> ParseExtraFeatures(std::string_view name);

/// The extra features `set` of `grasp` on the cloud `points_W` (indexed by `cloud`), with the
/// target's points removed as FeatureExtractor::Compute removes them.
/// @throws std::invalid_argument as FeatureExtractor::Compute.
std::vector<int> ComputeExtraFeatures(ExtraFeatures set, const FeatureExtractor& paper,
                                      std::span<const Eigen::Vector3f> points_W,
                                      const CloudIndex& cloud, const Grasp& grasp,
                                      const TargetInstance* target);

}  // namespace binpick::core
