#pragma once
/// @file
/// How far a pose estimate is from the truth, modulo a part's symmetry of revolution.

#include <optional>

#include <Eigen/Core>

#include "core/geometry.h"

namespace binpick::core {

/// A part's rotational symmetry, for comparing poses. A part is either without symmetry, or
/// has a continuous symmetry about an axis through a point (a part of revolution).
struct PartSymmetry {
  std::optional<Eigen::Vector3d> axis_O;  ///< unit axis in O
  Eigen::Vector3d point_O = Eigen::Vector3d::Zero();
  /// With axis_O: a half turn about an axis through point_O perpendicular to axis_O maps the
  /// part onto itself too (a plain cylinder, a ring), so the axis is compared up to its sign.
  bool end_flip = false;
};

/// The difference between an estimate and the truth, modulo the part's symmetry.
struct PoseError {
  double translation = 0;  ///< distance of the part-frame origins [m] (of the axis points,
                           ///< for a symmetric part)
  double rotation = 0;     ///< angle of the relative rotation [rad] (of the axes, for a
                           ///< symmetric part)
  /// True when within both limits [m, rad].
  bool Within(double max_translation, double max_rotation) const {
    return translation <= max_translation && rotation <= max_rotation;
  }
};
PoseError ComparePoses(const Pose& X_WO_estimate, const Pose& X_WO_true,
                       const PartSymmetry& symmetry);

}  // namespace binpick::core
