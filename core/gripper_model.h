#pragma once
/// @file
/// The two-finger gripper as binpick sees it: a parallel-jaw approximation of HiroNX's hand.
/// All lengths in metres, in the wrist (grasp) frame G: z = approach direction, y = finger
/// closing direction, x = y × z (paper Fig. 5). The fingers are centred on the z axis.

#include <span>
#include <string>
#include <string_view>

#include "core/geometry.h"

namespace binpick::core {

/// A grasp as executed: the wrist pose at the grasp and the two finger openings.
/// The preshape pose is the same wrist pose with the fingers at `preshape_opening`; the
/// approach pose is the preshape pose moved back by the gripper's approach distance along −z.
struct Grasp {
  Pose X_WG = Pose::Identity();  ///< wrist (grasp frame G) in the world frame W
  double preshape_opening = 0;   ///< distance between the fingers' inner faces at preshape [m]
  double grasp_opening = 0;      ///< distance between the inner faces when closed on the part [m]
};

/// Constant description of the gripper. Load with ParseGripperModelJson (format in
/// docs/formats.md); assets/grippers/hironx.json holds the default.
struct GripperModel {
  std::string name = "hironx-left-hand";
  double finger_width = 0.016;      ///< finger size along x [m]
  double finger_thickness = 0.008;  ///< finger size along y [m]
  double finger_length = 0.045;     ///< finger size along z, root to tip [m]
  double finger_base_z = 0.09;      ///< z of the finger roots in G (the palm face) [m]
  double preshape_opening = 0.06;   ///< inner-face distance at preshape [m]
  double approach_distance = 0.05;  ///< approach pose to preshape pose, along z [m]
  double margin = 0.002;            ///< swept-volume inflation for sensor noise [m] (paper VI)
  /// Finger joint model: each finger's inner face sits at
  /// closed_half_opening + link_length * sin(theta) from the z axis (theta in radians).
  double closed_half_opening = 0.0;  ///< [m]
  double link_length = 0.04;         ///< [m]
  double min_joint_angle = 0.0;      ///< [rad]
  double max_joint_angle = 1.0;      ///< [rad]
  /// The palm: a box below the finger roots, x in [−palm_width/2, palm_width/2], y spanning
  /// both fingers at preshape, z in [finger_base_z − palm_depth, finger_base_z].
  double palm_width = 0.030;  ///< [m]
  double palm_depth = 0.020;  ///< [m]

  /// z of the finger tips in G: the bottom of the swept volume [m].
  double tip_z() const { return finger_base_z + finger_length; }
  /// The widest inner-face distance the joints allow [m].
  double max_opening() const;
  /// The inner-face distance for finger joint angles `theta` = (theta_1, theta_2) [rad]:
  /// the sum of both fingers' half-openings.
  /// @throws std::invalid_argument if theta does not have two finite entries within the
  ///   joint range.
  double OpeningFromJointAngles(std::span<const double> theta) const;
  /// Checks every field. @throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

/// Parses the JSON gripper format (docs/formats.md). Missing optional fields keep the defaults.
/// @throws std::invalid_argument on malformed JSON, a wrong format tag or version, or a bad
///   value (the message names the field).
GripperModel ParseGripperModelJson(std::string_view json_text);

/// The JSON text of `gripper`, in the format ParseGripperModelJson reads.
std::string GripperModelToJson(const GripperModel& gripper);

}  // namespace binpick::core
