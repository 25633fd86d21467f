#include "app/sim_trials.h"

#include "app/pick_trials.h"

#include <cmath>
#include <stdexcept>

#include "core/cloud_index.h"
#include "core/grasp_planner.h"

namespace binpick::app {

SimTrialRunner::SimTrialRunner(SimTrialSetup setup)
    : setup_(std::move(setup)),
      extractor_(setup_.cell != nullptr ? setup_.cell->gripper() : core::GripperModel{},
                 core::FeatureConfig{}),
      arm_(core::ArmModel::HiroNxLeftArm()) {
  if (setup_.cell == nullptr) throw std::invalid_argument("SimTrialRunner: no cell");
  if (setup_.grasps.empty()) throw std::invalid_argument("SimTrialRunner: empty grasp database");
  surface_ = std::make_unique<core::TargetSurface>(setup_.cell->config().part.mesh);
  bin_mesh_ = setup_.cell->config().bin.Mesh();
}

SimTrialRunner::~SimTrialRunner() = default;

bool SimTrialRunner::Reachable(const core::Grasp& grasp_W) const {
  if (core::GripperCollidesWithMesh(setup_.cell->gripper(), grasp_W.X_WG, grasp_W.grasp_opening,
                                    bin_mesh_)) {
    return false;
  }
  const auto at_grasp = arm_.Solve(grasp_W.X_WG);
  if (!at_grasp) return false;
  const core::Pose X_WA =
      grasp_W.X_WG * Eigen::Translation3d(0, 0, -setup_.cell->gripper().approach_distance);
  return arm_.Solve(X_WA, *at_grasp).has_value();
}

SimTrial SimTrialRunner::Run(uint64_t seed) {
  sim::SimulatedCell& cell = *setup_.cell;
  if (auto pile = cell.NewPile(seed); !pile) throw std::runtime_error(pile.error());
  auto frame = cell.Capture();
  if (!frame) throw std::runtime_error(frame.error());
  const std::vector<double> visible = cell.VisibleFractions();
  const std::vector<core::Pose> truth = cell.PartPoses();

  SimTrial trial;
  storage::TrialRecord& r = trial.record;
  r.source = storage::TrialSource::kSimulated;
  r.source_detail =
      "simulated cell, training mode; poses: ground truth of parts at least half visible "
      "(stand-in for pose estimation); reachability: arm IK at approach and grasp, no "
      "gripper-bin collision";
  r.seed = seed;
  r.part_id = setup_.part_id;
  r.gripper_id = setup_.gripper_id;
  r.depth = frame.value();

  std::vector<int> object_part;  // trial pose index → cell part index
  std::vector<core::Pose> object_poses;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (visible[i] < setup_.min_visible) continue;
    object_part.push_back(static_cast<int>(i));
    object_poses.push_back(truth[i]);
    storage::PartPoseRecord pose;
    pose.part_id = setup_.part_id;
    pose.X_WO = truth[i];
    pose.X_WO_true = truth[i];
    r.poses.push_back(pose);
  }
  const std::vector<core::GraspCandidate> candidates =
      core::MakeCandidates(setup_.grasps, object_poses, cell.gripper());
  trial.candidates = static_cast<int>(candidates.size());
  const std::vector<Eigen::Vector3f> cloud = core::DepthImageToCloud(frame.value());
  const core::CloudIndex index(cloud);
  core::SelectionConfig selection;
  selection.training_mode = true;
  const core::SelectionResult chosen = core::SelectGrasp(
      candidates, selection,
      [&](const core::GraspCandidate& c) {
        return Reachable(c.grasp_W) ? core::Reachability::kReachable
                                    : core::Reachability::kUnreachable;
      },
      [&](const core::GraspCandidate& c) {
        const core::TargetInstance target{surface_.get(), object_poses[c.object]};
        return extractor_.Compute(index, c.grasp_W, &target);
      },
      nullptr);
  r.candidates = CandidateRecords(candidates, chosen.candidates, {}, std::nullopt);
  for (const auto& cr : r.candidates) trial.reachable += cr.reachable;
  if (!chosen.chosen) return trial;  // nothing reachable: recorded, not executed

  const core::GraspCandidate& pick = candidates[*chosen.chosen];
  r.chosen_candidate = *chosen.chosen;
  r.executed_grasp = pick.grasp_W;
  r.features = chosen.candidates[*chosen.chosen].features;
  auto outcome = cell.Execute({pick.grasp_W, object_part[pick.object]});
  if (!outcome) throw std::runtime_error(outcome.error());
  trial.executed = true;
  trial.outcome = outcome.value();
  r.outcome = trial.outcome.success ? storage::Outcome::kSuccess : storage::Outcome::kFailure;
  r.label = storage::LabelOf(r.outcome);
  r.contacts = ContactRecords(trial.outcome.contacts, object_part);
  return trial;
}

}  // namespace binpick::app
