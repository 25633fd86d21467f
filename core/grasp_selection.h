#pragma once
/// @file
/// Grasp candidates and their selection (paper V): candidates = grasp database × estimated
/// part poses, split into f subsets by stability index; subset by subset, keep the reachable
/// candidates that the discriminator predicts to succeed and choose by I = −(αΣh + βΣd).

#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/discriminator.h"
#include "core/enum_names.h"
#include "core/features.h"
#include "core/gripper_model.h"

namespace binpick::core {

/// One entry of a part's grasp database: (°p_i, °R_i, θ_i, I_i) of paper eq. 2.
struct GraspRecord {
  Pose X_OG = Pose::Identity();             ///< wrist (grasp frame G) in the part frame O
  std::vector<double> finger_joint_angles;  ///< θ_i [rad], one per finger
  double stability = 0;                     ///< I_i, larger is more stable
};

/// A grasp database entry applied to one estimated part pose (paper eq. 3).
struct GraspCandidate {
  int object = 0;        ///< index of the part pose
  int grasp = 0;         ///< index in the grasp database
  Grasp grasp_W;         ///< wrist pose in W with the preshape and grasp openings
  double stability = 0;  ///< I_i
};

/// G_c for `database` at `object_poses` (X_WO of each part), object-major order.
/// @throws std::invalid_argument if a record's joint angles are invalid for `gripper`, or the
///   grasp opening exceeds the preshape opening.
std::vector<GraspCandidate> MakeCandidates(std::span<const GraspRecord> database,
                                           std::span<const Pose> object_poses,
                                           const GripperModel& gripper);

/// The quality split of paper eq. 4.
struct QualitySplit {
  /// t_1 > t_2 > … > t_{f−1}: subset 0 holds I > t_1, subset k holds t_{k+1} < I <= t_k, the
  /// last holds I <= t_{f−1}. Fewer than f−1 thresholds when ties leave no cut.
  std::vector<double> thresholds;
  std::vector<int> subset_of;  ///< 0-based subset of each input
  int num_subsets() const { return static_cast<int>(thresholds.size()) + 1; }
};

/// Thresholds that make the f subsets as equal in size as possible: each cut goes to the tie
/// boundary of the sorted indices nearest to k·N/f (equal indices stay in one subset).
/// @throws std::invalid_argument if f < 1 or an index is not finite.
QualitySplit SplitByQuality(std::span<const double> stability, int f);

/// Why a candidate was or was not chosen.
enum class CandidateFate {
  kChosen,
  kUnreachable,      ///< IK found no arm configuration at the grasp or its approach
  kCollidesWithBox,  ///< the fingers or the palm hit the box
  kExcluded,         ///< reachable, but near a grasp that failed on the pile as it still is (clear)
  kPredictedFailure,  ///< the discriminator predicted failure
  kLowerIndex,        ///< eligible, but another in its subset had a higher index (or, by
                      ///< ChoiceRule::kScore, another anywhere a higher score)
  kLaterSubset,       ///< not evaluated: an earlier subset produced the choice
};

/// The fates' names, in the order selection decides them.
inline constexpr EnumNames<CandidateFate, 7> kCandidateFateNames{
    {{{CandidateFate::kChosen, "chosen"},
      {CandidateFate::kUnreachable, "unreachable"},
      {CandidateFate::kCollidesWithBox, "collides-with-box"},
      {CandidateFate::kExcluded, "excluded"},
      {CandidateFate::kPredictedFailure, "predicted-failure"},
      {CandidateFate::kLowerIndex, "lower-index"},
      {CandidateFate::kLaterSubset, "later-subset"}}}};
/// "chosen", "unreachable", "collides-with-box", "excluded", "predicted-failure",
/// "lower-index" or "later-subset".
std::string_view CandidateFateName(CandidateFate fate);
/// The fate a CandidateFateName names, or nullopt for any other text.
std::optional<CandidateFate> ParseCandidateFate(std::string_view name);

/// What selection found out about one candidate.
struct CandidateEvaluation {
  int subset = 0;
  CandidateFate fate = CandidateFate::kLaterSubset;
  std::optional<SweptVolumeFeatures> features;  ///< for reachable, evaluated candidates
  std::optional<Prediction> prediction;         ///< when a discriminator was used
  double index = 0;  ///< I = −(αΣh + βΣd) [m] (training mode: the stability index)
};

/// What the reachability check found for one candidate.
enum class Reachability {
  kReachable,
  kUnreachable,      ///< no arm configuration (IK) at the grasp or its approach
  kCollidesWithBox,  ///< the fingers or the palm hit the box
};

/// How discriminator mode chooses among the candidates predicted to succeed.
enum class ChoiceRule {
  /// The paper's (V): subset by subset in order of stability, the first subset with any
  /// predicted to succeed; among them the highest I.
  kIndex,
  /// Ours: every subset evaluated; among all predicted to succeed, the highest prediction score
  /// (Prediction::score: the one the discriminator is surest of); ties to the higher I. Which
  /// trials find a candidate predicted to succeed is the same as with kIndex.
  kScore,
};

/// "index" or "score".
inline constexpr EnumNames<ChoiceRule, 2> kChoiceRuleNames{
    {{{ChoiceRule::kIndex, "index"}, {ChoiceRule::kScore, "score"}}}};
std::string_view ChoiceRuleName(ChoiceRule rule);

/// The rule named `name` (ChoiceRuleName). @throws std::invalid_argument naming it otherwise.
ChoiceRule ParseChoiceRule(std::string_view name);

/// Parameters of selection.
struct SelectionConfig {
  int num_subsets = 3;  ///< f (paper VI)
  double alpha = 1.0;   ///< weight of Σh in I (dimensionless; I is in metres)
  double beta = 1.0;    ///< weight of Σd in I
  /// Training mode (paper IV-B): α = β = 0, no discriminator, choose by stability index.
  bool training_mode = false;
  /// Evaluate a subset's candidates (reachability, features, prediction) in parallel (TBB).
  /// The callbacks must then be safe to call from several threads. The result is the same.
  bool parallel = false;
  /// With a discriminator, outside training mode: how the predicted successes are chosen among.
  ChoiceRule rule = ChoiceRule::kIndex;
};

/// The choice and every candidate's fate.
struct SelectionResult {
  std::optional<int> chosen;  ///< index into the candidates; nullopt when none qualifies
  QualitySplit split;
  std::vector<CandidateEvaluation> candidates;
};

/// Selects a grasp. `is_reachable` and `compute_features` are called only for candidates of
/// the subsets evaluated (reachable ones only, for features). `discriminator` may be null: in
/// training mode it is ignored; otherwise null means every reachable candidate is eligible.
/// Ties in I go to the higher stability index, then to the lower candidate index. With
/// config.rule kScore and a discriminator, every subset is evaluated and the highest score
/// among the predicted successes chooses (ties: as above). `is_excluded`, when given, is
/// asked of each reachable candidate; an excluded one is neither featured nor predicted
/// (CandidateFate::kExcluded).
/// @throws std::invalid_argument for a bad config (f < 1, negative or non-finite α, β).
SelectionResult SelectGrasp(
    std::span<const GraspCandidate> candidates, const SelectionConfig& config,
    const std::function<Reachability(const GraspCandidate&)>& is_reachable,
    const std::function<SweptVolumeFeatures(const GraspCandidate&)>& compute_features,
    const Discriminator* discriminator,
    const std::function<bool(const GraspCandidate&)>& is_excluded = {});

}  // namespace binpick::core
