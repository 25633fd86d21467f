#pragma once
/// @file
/// Rule-labelled synthetic picking scenes: a stand-in data source until the simulated cell
/// (MuJoCo) exists. It is NOT physics: the label comes from the documented contact rule in
/// docs/learning.md. The features, however, are computed by the real FeatureExtractor on a
/// ray-cast 2.5-D cloud, so everything downstream (training, evaluation) runs for real.

#include <cstdint>
#include <vector>

#include "core/features.h"
#include "core/random.h"

namespace binpick::core {

/// An oriented box part of a synthetic scene.
struct SceneBox {
  Pose X_WB = Pose::Identity();                            ///< box centre frame in W
  Eigen::Vector3d size = Eigen::Vector3d::Constant(0.03);  ///< [m]
};

/// One synthetic trial: a target box on the floor, up to two neighbours on each side, a
/// top-down grasp on the target, the cloud a top-down sensor sees, and the rule's label.
struct SyntheticTrial {
  SceneBox target;
  std::vector<SceneBox> neighbours;
  Grasp grasp;
  std::vector<Eigen::Vector3f> cloud_W;  ///< ray-cast points with noise [m]
  int label = 1;                         ///< +1 success, −1 failure (after label noise)
  int rule_label = 1;                    ///< the contact rule's verdict before noise
};

/// Parameters of the generator.
struct SyntheticSceneConfig {
  double neighbour_probability = 0.8;  ///< chance of a neighbour beside each finger
  double blocker_probability = 0.35;   ///< chance that a second part backs that neighbour
  double label_noise = 0.05;           ///< fraction of labels flipped
  double pixel_pitch = 0.002;          ///< spacing of the sensor's rays [m]
  double depth_noise = 0.0008;         ///< standard deviation of depth noise [m]
};

/// Draws one trial with `rng`. @throws std::invalid_argument for a config out of range.
SyntheticTrial MakeSyntheticTrial(const GripperModel& gripper, const SyntheticSceneConfig& config,
                                  Rng& rng);

/// The heights the top-down sensor sees: for each (x, y) ray the highest box surface.
/// Exposed for tests. Returns nullopt where the ray hits nothing above z = 0.
std::optional<double> TopSurfaceHeight(const std::vector<SceneBox>& boxes, double x, double y);

}  // namespace binpick::core
