#pragma once
/// @file
/// A pinhole depth camera and the back-projection of its depth images into clouds.
/// Camera frame C: z forward (optical axis), x right, y down (image rows), metres.

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"

namespace binpick::core {

/// Intrinsics of a pinhole camera [pixels].
struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 570.3;  ///< focal length along x [px] (Xtion PRO-like: 58° horizontal FOV)
  double fy = 570.3;  ///< focal length along y [px]
  double cx = 319.5;  ///< principal point [px]
  double cy = 239.5;
  /// @throws std::invalid_argument naming the bad value.
  void Validate() const;
};

/// A depth image: row-major depth values in units of `depth_unit` metres, 0 = no return.
struct DepthImage {
  PinholeCamera camera;
  double depth_unit = 0.001;     ///< metres per depth count (1 mm quantisation)
  Pose X_WC = Pose::Identity();  ///< camera in the world
  std::vector<uint16_t> depth;   ///< width · height values

  /// @throws std::invalid_argument if the size does not match the camera or the unit is bad.
  void Validate() const;
};

/// Whether two depth images are of the same camera: intrinsics, size, depth unit and pose
/// (within 1e-12).
bool SameCamera(const DepthImage& a, const DepthImage& b);

/// The world-frame points of every pixel with a return (depth > 0), row by row.
/// @throws std::invalid_argument if the image is invalid.
std::vector<Eigen::Vector3f> DepthImageToCloud(const DepthImage& image);

/// The pixel (row-major index into `image.depth`) of each point of DepthImageToCloud(image).
std::vector<int> CloudPixels(const DepthImage& image);

}  // namespace binpick::core
