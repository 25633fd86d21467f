#pragma once
/// @file
/// The arm that carries the gripper: a serial chain of revolute joints, its forward kinematics
/// and inverse kinematics (Orocos KDL's Levenberg–Marquardt solver, inside the .cc). Frames:
/// world W (the cell's), arm base B, wrist grasp frame G (gripper_model.h). Metres, radians.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/geometry.h"

namespace binpick::core {

/// One revolute joint: from the previous joint's frame, a translation, then a rotation about
/// `axis` (unit, in the frame after the translation) by the joint angle.
struct ArmJoint {
  std::string name;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< [m]
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double lower = -3.14;  ///< joint limit [rad]
  double upper = 3.14;   ///< joint limit [rad]
};

/// A constant description of the arm.
struct ArmModel {
  std::string name;
  Pose X_WB = Pose::Identity();  ///< the arm's base in the world
  std::vector<ArmJoint> joints;
  Pose X_LG = Pose::Identity();  ///< the grasp frame G in the last joint's frame L
  std::vector<double> rest;      ///< a comfortable configuration, the first IK seed [rad]

  /// An equivalent of HiroNX's left arm placed beside the simulated cell's bin
  /// (docs/robot-cell.md has the numbers and what they are based on).
  static ArmModel HiroNxLeftArm();
  /// @throws std::invalid_argument naming the bad joint or field.
  void Validate() const;
};

/// Forward and inverse kinematics of an arm. Constant after construction; Solve and Forward are
/// safe to call from several threads at once.
class ArmKinematics {
 public:
  /// @throws std::invalid_argument for an invalid model.
  explicit ArmKinematics(ArmModel model);
  ~ArmKinematics();
  ArmKinematics(const ArmKinematics&) = delete;
  ArmKinematics& operator=(const ArmKinematics&) = delete;

  const ArmModel& model() const { return model_; }
  /// X_WG for joint angles q. @throws std::invalid_argument for a wrong count.
  Pose Forward(std::span<const double> q) const;
  /// Joint angles within the limits that put G at X_WG to within 0.5 mm and 0.5 mrad, or
  /// nullopt (out of reach, or no solution found from the seeds: `seed` when given, then the
  /// rest configuration and a few deterministic variants of it).
  std::optional<std::vector<double>> Solve(const Pose& X_WG,
                                           std::span<const double> seed = {}) const;

 private:
  struct Impl;
  ArmModel model_;
  Impl* impl_;
};

}  // namespace binpick::core
