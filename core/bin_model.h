#pragma once
/// @file
/// The bin the parts lie in: a floor and four walls. World frame W: z up, origin at the centre
/// of the floor's top face, metres.

#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"

namespace binpick::core {

/// The bin: a floor and four walls, centred at the origin of W with its floor's top at z = 0.
struct BinModel {
  double inner_x = 0.17;      ///< inside length along x [m]
  double inner_y = 0.14;      ///< inside width along y [m]
  double wall_height = 0.08;  ///< top of the walls above the floor's top face [m]
  double wall_thickness = 0.01;
  double floor_thickness = 0.01;
  /// The bin's solid pieces as boxes in W: floor, −x, +x, −y, +y walls.
  std::vector<Box> Pieces() const;
  /// The pieces as one closed-box-per-piece triangle mesh in W (for the sensor and collision
  /// checks against the bin).
  TriangleMesh Mesh() const;
  /// The outer footprint half-sizes (x, y) [m].
  Eigen::Vector2d OuterHalfSize() const;
  /// True when the world point lies over the inside of the bin, no higher than 0.1 m above
  /// its rim.
  bool Inside(const Eigen::Vector3d& p_W) const;
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

}  // namespace binpick::core
