#include "core/pose_error.h"

#include <algorithm>
#include <cmath>

namespace binpick::core {

PoseError ComparePoses(const Pose& X_WO_estimate, const Pose& X_WO_true,
                       const PartSymmetry& symmetry) {
  PoseError e;
  if (symmetry.axis_O) {
    const Eigen::Vector3d a = symmetry.axis_O->normalized();
    const Eigen::Vector3d p_est = X_WO_estimate * symmetry.point_O;
    const Eigen::Vector3d p_true = X_WO_true * symmetry.point_O;
    e.translation = (p_est - p_true).norm();
    double c = (X_WO_estimate.linear() * a).dot(X_WO_true.linear() * a);
    if (symmetry.end_flip) c = std::abs(c);
    e.rotation = std::acos(std::clamp(c, -1.0, 1.0));
  } else {
    e.translation = (X_WO_estimate.translation() - X_WO_true.translation()).norm();
    const Eigen::AngleAxisd d(X_WO_estimate.linear().transpose() * X_WO_true.linear());
    e.rotation = std::abs(d.angle());
  }
  return e;
}

}  // namespace binpick::core
