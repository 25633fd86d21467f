#pragma once
/// @file
/// The picking pipeline of paper section III, from a captured depth frame to the chosen grasp:
/// segment → estimate part poses (gated) → grasp candidates (database × accepted poses) → split
/// into f quality subsets → per subset, in parallel: box collision and the arm's IK, swept-volume
/// features, the discriminator → choice by the index I. It only reads the frame: the same code
/// serves the simulated cell and a real one (`core::RobotCell`). World frame W, metres.

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/arm_kinematics.h"
#include "core/bin_clearing.h"
#include "core/camera.h"
#include "core/discriminator.h"
#include "core/features.h"
#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/perception/pose_estimation.h"
#include "core/perception/segmentation.h"

namespace binpick::core {

/// What the pipeline is made of; constant for a run.
struct PipelineConfig {
  TriangleMesh part_mesh;           ///< in the part frame O
  std::vector<GraspRecord> grasps;  ///< the part's database
  GripperModel gripper;
  TriangleMesh bin_mesh;            ///< in W: what the gripper must not hit
  SegmentationConfig segmentation;  ///< box_inside and part_extents included
  /// With pose.frame_ranking set, the frame is segmented by its pixel grid (SegmentFrame)
  /// rather than as a cloud (SegmentCloud).
  PoseEstimationConfig pose;
  FeatureConfig features;
  SelectionConfig selection;  ///< training_mode is set per decision
  ArmModel arm = ArmModel::HiroNxLeftArm();
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Everything one decision found, for the store and the GUI.
struct Decision {
  std::vector<Eigen::Vector3f> cloud;  ///< DepthImageToCloud of the frame
  std::vector<Segment> segments;
  std::vector<std::optional<PoseEstimate>> estimates;  ///< per segment
  /// The estimated poses, accepted or not: segment index and estimate. Candidates use only the
  /// accepted ones; `GraspCandidate::object` indexes this list.
  std::vector<std::pair<int, PoseEstimate>> poses;
  std::vector<GraspCandidate> candidates;
  SelectionResult selection;
  std::vector<std::vector<double>> joints;  ///< per candidate: the arm at the grasp, if solved
  std::optional<int> chosen;                ///< index into candidates
  /// With a discriminator and no candidate predicted to succeed, `chosen` is the one with the
  /// highest score among the predicted failures, and this is set.
  bool chosen_predicted_failure = false;
  /// Stage times [s]: "cloud", "segment", "pose", "candidates", "select", "decide" (the sum).
  std::vector<std::pair<std::string, double>> timings;
};

/// The pipeline. Decide is const and may run from one thread at a time per instance (it uses
/// all cores itself).
class PickingPipeline {
 public:
  /// Builds the pose estimator's view database (about 1 s), unless `estimator` is given: one
  /// built from config.part_mesh and config.pose (another pipeline's, shared by the workers of
  /// a run; a different part or perception is an invariant violation and aborts).
  /// @throws std::invalid_argument for a bad config.
  explicit PickingPipeline(PipelineConfig config,
                           std::shared_ptr<const PoseEstimator> estimator = nullptr);
  ~PickingPipeline();
  PickingPipeline(const PickingPipeline&) = delete;
  PickingPipeline& operator=(const PickingPipeline&) = delete;

  const PipelineConfig& config() const;
  const PoseEstimator& estimator() const;
  /// The estimator, for another pipeline of the same part and perception to share.
  std::shared_ptr<const PoseEstimator> shared_estimator() const;

  /// Decides a grasp on `frame`. Training mode (paper IV-B): α = β = 0, no discriminator, choice
  /// by stability index. Otherwise `discriminator` (may be null: every reachable candidate is
  /// eligible) predicts each reachable candidate and `rule` chooses among the predicted
  /// successes (the paper's: I = −(αΣh + βΣd) in the first subset with any). Candidates near
  /// one of `excluded` (NearGrasp with `near`) are not chosen (CandidateFate::kExcluded): grasps
  /// that failed on the pile as it still is. With `prior` (the same pile's frame, segments and
  /// estimates before the last pick), a segment the pick did not change keeps its pose when it
  /// passes the gates again (incremental perception: PoseEstimator::EstimateSegments).
  Decision Decide(const DepthImage& frame, bool training_mode, const Discriminator* discriminator,
                  ChoiceRule rule = ChoiceRule::kIndex, std::span<const Grasp> excluded = {},
                  const GraspNeighbourhood& near = {},
                  const PriorPerception* prior = nullptr) const;

  /// Whether the gripper at `grasp_W` misses the bin and the arm reaches it and its approach
  /// pose; the joints at the grasp when it does.
  std::pair<Reachability, std::vector<double>> Reach(const Grasp& grasp_W) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace binpick::core
