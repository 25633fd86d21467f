// Which of the pose estimator's gates an estimate failed (PoseEstimate::accepted's terms).
#include "core/perception/pose_estimation.h"

namespace binpick::core {

std::vector<std::string_view> FailedPoseGates(const PoseEstimate& estimate,
                                              const PoseEstimationConfig& config) {
  if (estimate.accepted) return {};
  std::vector<std::string_view> failed;
  if (estimate.error > config.max_error) failed.push_back("error");
  const double max_violations =
      config.frame_ranking ? config.frame_max_violations : config.max_violations;
  if (estimate.violations > max_violations) failed.push_back("violations");
  if (estimate.outside > config.container_margin) failed.push_back("outside");
  if (estimate.ambiguous) failed.push_back("ambiguous");
  if (estimate.claimed) failed.push_back("claimed");
  if (config.frame_ranking &&
      estimate.inlier_fraction + estimate.neighbour_fraction < config.frame_min_inliers) {
    failed.push_back("inliers");
  }
  if (failed.empty()) failed.push_back("other");
  return failed;
}

}  // namespace binpick::core
