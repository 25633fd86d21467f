#pragma once
/// @file
/// One cluster of a cloud: what segmentation finds and the trial store keeps.

#include <vector>

#include <Eigen/Core>

namespace binpick::core {

/// One cluster of the cloud.
struct Segment {
  std::vector<int> indices;                            ///< into the input cloud
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< [m, W]
  Eigen::Vector3d extents =
      Eigen::Vector3d::Zero();  ///< PrincipalExtents (segmentation.h), sorted [m]
  bool part_sized = false;      ///< its bounding box is similar in size to the part's
};

}  // namespace binpick::core
