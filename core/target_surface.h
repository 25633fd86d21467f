#pragma once
/// @file
/// Distances from points to a part's surface, used to remove the target's own points from the
/// swept volume (paper IV-A). Backed by VTK's vtkStaticCellLocator (exact point-to-triangle
/// distances); VTK stays inside target_surface.cc.

#include <memory>

#include "core/geometry.h"

namespace binpick::core {

/// A constant, thread-safe point-to-surface distance oracle for one part mesh (part frame O).
class TargetSurface {
 public:
  /// @throws std::invalid_argument if the mesh fails TriangleMesh::Validate.
  explicit TargetSurface(const TriangleMesh& mesh_O);

  /// The distance from p_O (part frame) to the nearest point of the surface [m].
  double Distance(const Eigen::Vector3d& p_O) const;
  /// True when the surface comes within `radius` [m] of p_O; faster than Distance() when
  /// most points are far.
  bool IsWithin(const Eigen::Vector3d& p_O, double radius) const;
  /// The mesh's bounds in O.
  const Box& bounds() const { return bounds_; }

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  Box bounds_;
};

/// A part at a pose: the target of a grasp whose points are removed from the swept volume.
struct TargetInstance {
  const TargetSurface* surface = nullptr;  ///< not owned; must outlive the instance
  Pose X_WO = Pose::Identity();            ///< part frame O in the world frame W
};

}  // namespace binpick::core
