#pragma once
/// @file
/// A stored trial as a Scene: the cloud (by class or by segment), the bin, the parts at their
/// estimated and true poses, the gripper at the chosen grasp and at its approach pose, the
/// fingers' swept volumes, the grasp frame, and optionally every candidate by its fate.
/// Frames: everything in the world frame W [m].
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/features.h"
#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "render/camera.h"
#include "render/scene.h"

namespace binpick::render {

/// How the cloud's points are coloured.
enum class CloudColoring {
  kClass,    ///< inside the swept volume / removed as the target's / other (shaded by height)
  kSegment,  ///< one colour per segment of the pipeline; unsegmented points dim
};

/// Layers of a trial scene (the GUI's toggles).
struct TrialSceneOptions {
  CloudColoring coloring = CloudColoring::kClass;
  /// The cloud's classes: the points in the executed grasp's swept volume (with the target's),
  /// and all others (by segment: the points in a segment, and the rest).
  bool volume_points = true;
  bool other_points = true;
  bool bin = true;
  bool estimated_poses = true;
  bool true_poses = true;
  bool gripper = true;        ///< at the grasp (closed) and at the approach pose (preshape)
  bool swept_volumes = true;  ///< approach and closing sweeps of both fingers
  bool grasp_axes = true;
  bool candidates = false;  ///< every candidate's finger-tip centre and approach, by fate
  float point_size_px = 2.5f;

  bool operator==(const TrialSceneOptions&) const = default;
};

/// The constant inputs of a trial's scene besides the trial itself.
struct TrialAssets {
  std::shared_ptr<const core::TriangleMesh> part_mesh;  ///< in the part frame O; may be null
  core::GripperModel gripper;
  core::FeatureConfig features;  ///< to classify the swept volume's points
  std::vector<core::Box> bin;    ///< the bin's solid pieces in W; empty when unknown (imported)
};

/// A trial's scene with what the camera presets and legends need.
struct TrialScene {
  Scene scene;
  int inside = 0;      ///< points in the executed grasp's swept volume (the features' n)
  int target = 0;      ///< points in the volume removed as the target's own
  int other = 0;       ///< all other finite points
  core::Box overview;  ///< what the top and front views frame (bin, or the cloud)
  std::optional<core::Box> grasp_region;  ///< the swept volume and gripper, for the grasp view
  std::optional<core::Pose> X_WG;         ///< the executed grasp's wrist pose
};

/// What a trial's scene shows of the trial: a plain description, filled by whoever holds the
/// trial (the app, from a stored trial), so that render knows no store.
struct TrialView {
  int64_t id = 0;  ///< named in errors
  struct Segment {
    std::vector<int> indices;  ///< the segment's points: indices into the cloud, increasing
  };
  std::vector<Segment> segments;
  struct PartPose {
    core::Pose X_WO = core::Pose::Identity();  ///< estimated [W]
    std::optional<core::Pose> X_WO_true;       ///< ground truth, where the source knows it
    bool accepted = true;                      ///< passed the estimator's gates
  };
  std::vector<PartPose> poses;
  struct Candidate {
    int object = 0;  ///< index into `poses`
    core::Grasp grasp_W;
    core::CandidateFate fate = core::CandidateFate::kLaterSubset;
  };
  std::vector<Candidate> candidates;
  std::optional<int> chosen_candidate;  ///< index into `candidates`
  std::optional<core::Grasp> executed_grasp;
};

/// Builds the scene of `trial` on `cloud_W` (its cloud in W, e.g. Store::LoadCloud's).
/// @throws std::invalid_argument if a segment index lies outside the cloud or the trial's
///   chosen candidate refers to a missing pose.
TrialScene BuildTrialScene(const TrialView& trial, std::span<const Eigen::Vector3f> cloud_W,
                           const TrialAssets& assets, const TrialSceneOptions& options);

/// The camera of a preset view of the scene, for width / height `aspect`. The grasp view
/// falls back to the front view when the trial executed no grasp.
OrbitCamera TrialCamera(const TrialScene& scene, ViewPreset preset, double aspect);

/// "top", "front" or "grasp".
std::string_view ViewPresetName(ViewPreset v);
std::optional<ViewPreset> ParseViewPreset(std::string_view s);

/// The colours the scene uses, for legends.
struct LegendEntry {
  std::string name;
  Rgba color;
};
/// The legend of the layers `options` turns on.
std::vector<LegendEntry> TrialLegend(const TrialSceneOptions& options);
/// The colour of candidates of `fate`.
Rgba FateColor(core::CandidateFate fate);
/// The colour of segment `i` (a 10-colour cycle).
Rgba SegmentColor(int i);

}  // namespace binpick::render
