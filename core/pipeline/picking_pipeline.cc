#include "core/pipeline/picking_pipeline.h"

#include <chrono>
#include <stdexcept>

#include "core/cloud_index.h"
#include "core/error.h"
#include "core/grasp_planner.h"
#include "core/target_surface.h"

namespace binpick::core {

namespace {
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

void PipelineConfig::Validate() const {
  BINPICK_THROW_UNLESS(!part_mesh.faces.empty(), "pipeline part_mesh has no faces");
  BINPICK_THROW_UNLESS(!grasps.empty(), "pipeline grasp database is empty");
  BINPICK_THROW_UNLESS(!bin_mesh.faces.empty(), "pipeline bin_mesh has no faces");
  gripper.Validate();
  segmentation.Validate();
  pose.Validate();
}

struct PickingPipeline::Impl {
  PipelineConfig config;
  std::shared_ptr<const PoseEstimator> estimator;
  std::unique_ptr<TargetSurface> surface;
  std::unique_ptr<FeatureExtractor> extractor;
  std::unique_ptr<ArmKinematics> arm;
};

PickingPipeline::PickingPipeline(PipelineConfig config,
                                 std::shared_ptr<const PoseEstimator> estimator)
    : impl_(std::make_unique<Impl>()) {
  config.Validate();
  impl_->config = std::move(config);
  const PipelineConfig& c = impl_->config;
  if (estimator) {
    const PoseEstimationConfig& e = estimator->config();
    // an estimator of this part's database settings and perception (frame or cloud)
    BINPICK_DEMAND(e.frame_ranking == c.pose.frame_ranking &&
                   PoseEstimator::DatabaseKey(c.part_mesh, e) ==
                       PoseEstimator::DatabaseKey(c.part_mesh, c.pose));
    impl_->estimator = std::move(estimator);
  } else {
    impl_->estimator = std::make_shared<const PoseEstimator>(c.part_mesh, c.pose);
  }
  impl_->surface = std::make_unique<TargetSurface>(c.part_mesh);
  impl_->extractor = std::make_unique<FeatureExtractor>(c.gripper, c.features);
  impl_->arm = std::make_unique<ArmKinematics>(c.arm);
}

PickingPipeline::~PickingPipeline() = default;

const PipelineConfig& PickingPipeline::config() const { return impl_->config; }
const PoseEstimator& PickingPipeline::estimator() const { return *impl_->estimator; }
std::shared_ptr<const PoseEstimator> PickingPipeline::shared_estimator() const {
  return impl_->estimator;
}

std::pair<Reachability, std::vector<double>> PickingPipeline::Reach(const Grasp& grasp_W) const {
  const PipelineConfig& c = impl_->config;
  if (GripperCollidesWithMesh(c.gripper, grasp_W.X_WG, grasp_W.grasp_opening, c.bin_mesh)) {
    return {Reachability::kCollidesWithBox, {}};
  }
  auto at_grasp = impl_->arm->Solve(grasp_W.X_WG);
  if (!at_grasp) return {Reachability::kUnreachable, {}};
  const Pose X_WA = grasp_W.X_WG * Eigen::Translation3d(0, 0, -c.gripper.approach_distance);
  if (!impl_->arm->Solve(X_WA, *at_grasp)) return {Reachability::kUnreachable, {}};
  return {Reachability::kReachable, std::move(*at_grasp)};
}

Decision PickingPipeline::Decide(const DepthImage& frame, bool training_mode,
                                 const Discriminator* discriminator, ChoiceRule rule,
                                 std::span<const Grasp> excluded, const GraspNeighbourhood& near,
                                 const PriorPerception* prior) const {
  const PipelineConfig& c = impl_->config;
  Decision d;
  const auto start = Clock::now();
  auto t = Clock::now();
  d.cloud = DepthImageToCloud(frame);
  d.timings.emplace_back("cloud", Since(t));

  t = Clock::now();
  d.segments = c.pose.frame_ranking ? SegmentFrame(frame, c.segmentation)
                                    : SegmentCloud(d.cloud, c.segmentation);
  d.timings.emplace_back("segment", Since(t));

  t = Clock::now();
  d.estimates = impl_->estimator->EstimateSegments(frame, d.cloud, d.segments, prior);
  d.timings.emplace_back("pose", Since(t));

  t = Clock::now();
  std::vector<Pose> accepted;
  std::vector<int> pose_of_accepted;
  for (size_t s = 0; s < d.estimates.size(); ++s) {
    if (!d.estimates[s]) continue;
    if (d.estimates[s]->accepted) {
      pose_of_accepted.push_back(static_cast<int>(d.poses.size()));
      accepted.push_back(d.estimates[s]->X_WO);
    }
    d.poses.emplace_back(static_cast<int>(s), *d.estimates[s]);
  }
  d.candidates = MakeCandidates(c.grasps, accepted, c.gripper);
  for (GraspCandidate& cand : d.candidates) {
    cand.object = pose_of_accepted[static_cast<size_t>(cand.object)];  // index into d.poses
  }
  d.joints.resize(d.candidates.size());
  const CloudIndex index(d.cloud);
  d.timings.emplace_back("candidates", Since(t));

  t = Clock::now();
  SelectionConfig selection = c.selection;
  selection.training_mode = training_mode;
  selection.parallel = true;
  selection.rule = rule;
  const GraspCandidate* first = d.candidates.data();
  const std::optional<ExtraFeatures> extra =
      !training_mode && discriminator != nullptr ? discriminator->extra_features() : std::nullopt;
  d.selection = SelectGrasp(
      d.candidates, selection,
      [&](const GraspCandidate& cand) {
        auto [reach, joints] = Reach(cand.grasp_W);
        d.joints[static_cast<size_t>(&cand - first)] = std::move(joints);
        return reach;
      },
      [&](const GraspCandidate& cand) {
        const TargetInstance target{impl_->surface.get(),
                                    d.poses[static_cast<size_t>(cand.object)].second.X_WO};
        if (!extra) return impl_->extractor->Compute(index, cand.grasp_W, &target);
        // the model reads an extra feature set's counts after the paper's features
        std::vector<ClassifiedPoint> points;
        SweptVolumeFeatures f = impl_->extractor->Compute(index, cand.grasp_W, &target, &points);
        f.extra = AppendedFeatures(*extra, *impl_->extractor, d.cloud, index, cand.grasp_W, &target,
                                   points);
        return f;
      },
      discriminator,
      excluded.empty()
          ? std::function<bool(const GraspCandidate&)>{}
          : [&](const GraspCandidate& cand) { return NearAnyGrasp(cand.grasp_W, excluded, near); });
  d.chosen = d.selection.chosen;
  if (!d.chosen && !training_mode && discriminator != nullptr) {
    // nothing predicted to succeed: the candidate predicted most likely to (paper VI executes
    // it; `pick --stop-on-predicted-failure` skips instead)
    for (size_t i = 0; i < d.candidates.size(); ++i) {
      const CandidateEvaluation& e = d.selection.candidates[i];
      if (e.fate != CandidateFate::kPredictedFailure) continue;
      if (!d.chosen ||
          e.prediction->score >
              d.selection.candidates[static_cast<size_t>(*d.chosen)].prediction->score) {
        d.chosen = static_cast<int>(i);
      }
    }
    if (d.chosen) {
      d.selection.candidates[static_cast<size_t>(*d.chosen)].fate = CandidateFate::kChosen;
      d.chosen_predicted_failure = true;
    }
  }
  d.timings.emplace_back("select", Since(t));
  d.timings.emplace_back("decide", Since(start));
  return d;
}

}  // namespace binpick::core
