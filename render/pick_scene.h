#pragma once
/// @file
/// One moment of a pick as a scene, for replays drawn frame by frame: the bin, every part in
/// the bin at its pose (the target, the parts touched so far, the rest), the gripper at the
/// palm's pose with its fingers apart by the opening. Plain inputs: no store, no cell.
#include <vector>

#include "core/geometry.h"
#include "render/camera.h"
#include "render/scene.h"
#include "render/trial_scene.h"

namespace binpick::render {

/// The cell's state at one moment of a pick.
struct PickMoment {
  std::vector<core::Pose> X_WO;              ///< every part of the cell [W]
  std::vector<bool> shown;                   ///< per part: drawn (false for parts set aside)
  int target = -1;                           ///< the part the pick means to take (−1: none)
  std::vector<bool> touched;                 ///< per part: touched by a finger or the palm so far
  core::Pose X_WG = core::Pose::Identity();  ///< the palm (wrist frame G) [W]
  double opening = 0;                        ///< the fingers' inner-face distance [m]
};

/// The scene of `moment` with the part mesh, gripper and bin of `assets`.
/// @throws std::invalid_argument when the per-part vectors differ in size or the part mesh is
///   missing.
Scene PickMomentScene(const TrialAssets& assets, const PickMoment& moment);

/// A front view of the pick: the bin, the space above it the part is lifted through (`lift`,
/// metres) and the start of the transfer along +x (at most 0.1 m of `transfer`).
OrbitCamera PickCamera(const TrialAssets& assets, double lift, double transfer, double aspect);

/// The colours PickMomentScene uses, for legends: target, touched part, other part, gripper.
std::vector<LegendEntry> PickLegend();

}  // namespace binpick::render
