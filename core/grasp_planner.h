#pragma once
/// @file
/// The grasp database of a part (paper III and V, eq. 2): antipodal two-finger grasps sampled
/// over the part's surface, free of gripper–part collision at preshape, during the approach
/// and closing sweeps and at the grasp, each with a stability index. Frames: part O, grasp G
/// (gripper_model.h). docs/robot-cell.md explains the index.

#include <optional>
#include <vector>

#include "core/geometry.h"
#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/part_model.h"
#include "core/random.h"

namespace binpick::core {

/// Parameters of the planner.
struct GraspPlannerConfig {
  int target_count = 170;            ///< grasps wanted (the paper's database has d = 172)
  int max_contact_samples = 40000;   ///< surface points tried before giving up
  int approach_angles = 8;           ///< approach directions tried per contact pair
  double max_normal_angle = 0.26;    ///< contact normal to grasp axis [rad] (15°, well inside
                                     ///< the friction cone atan 0.8 = 38.7°)
  double min_width = 0.004;          ///< narrowest part section grasped [m]
  double clearance = 0.004;          ///< preshape opening minus width, at least [m]
  double min_contact_depth = 0.006;  ///< contact point above the finger tip, range [m]
  double max_contact_depth = 0.030;
  double min_separation = 0.004;  ///< distinct grasps differ by this much position [m] …
  double min_rotation = 0.25;     ///< … or this much rotation [rad]
  double grip_force = 15;         ///< normal force of each finger [N] (the cell's limit)
  double gravity = 9.81;          ///< [m/s²]
  double pad_radius = 0.002;      ///< least effective radius of a finger's contact patch [m]
  double gravity_cone = 0.785;    ///< gravity directions considered, about +z_G [rad]
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// What the planner knows of one grasp besides its database record.
struct PlannedGrasp {
  GraspRecord record;               ///< X_OG, finger joint angles, stability index
  double width = 0;                 ///< part section between the contacts [m]
  Eigen::Vector3d contact_plus_O;   ///< contact of the +y finger, in O [m]
  Eigen::Vector3d contact_minus_O;  ///< contact of the −y finger, in O [m]
  double patch_radius = 0;          ///< effective contact patch radius used [m]
};

/// Plans up to config.target_count grasps, sorted by stability index, most stable first.
/// Deterministic for a given `rng` state. Returns fewer when the samples run out.
/// @throws std::invalid_argument for an invalid part, gripper or config.
std::vector<PlannedGrasp> PlanGrasps(const PartModel& part, const GripperModel& gripper,
                                     const GraspPlannerConfig& config, Rng& rng);

/// True when a closed triangle (a, b, c) and the axis-aligned box overlap (separating axes).
bool TriangleIntersectsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, const Box& box);

/// The gripper's solid parts at an opening, as boxes in G: the two fingers and the palm.
std::vector<Box> GripperBoxes(const GripperModel& gripper, double opening);

/// True when the gripper at X_OG collides with `mesh` (in O) anywhere along the pick's
/// motion before lifting: the approach sweep at preshape, the closing sweep down to
/// `grasp_opening` (less `contact_tolerance` at the inner faces, which touch the part), and
/// the palm's sweep.
bool GripperCollidesWithMesh(const GripperModel& gripper, const Pose& X_OG, double grasp_opening,
                             const TriangleMesh& mesh_O, double contact_tolerance = 0.0005);

/// The stability index of paper eq. 2's I_i as binpick defines it: the least factor by which
/// the part's weight could grow before a two-soft-finger grasp slips, over gravity directions
/// within `config.gravity_cone` of +z_G (docs/robot-cell.md has the model). Larger is more
/// stable. `com_G` is the part's centre of mass in G, `width` the distance between the contacts
/// (on the y axis, centred at the origin's x, z = `contact_z`).
double GravitySafetyFactor(const Eigen::Vector3d& com_G, double contact_z, double width,
                           double mass, double friction, double patch_radius,
                           const GraspPlannerConfig& config);

}  // namespace binpick::core
