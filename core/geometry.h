#pragma once
/// @file
/// Small geometric types shared by binpick. Poses use monogram notation: X_AB is frame B
/// expressed in frame A; p_AP is point P in frame A. Lengths in metres, angles in radians.

#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace binpick::core {

/// A rigid transform (rotation and translation, no scale).
using Pose = Eigen::Isometry3d;

/// An axis-aligned box [lo, hi] in some frame. Empty when any hi < lo.
struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< minimum corner [m]
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< maximum corner [m]

  /// True when `p` lies in the closed box.
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
  /// The box grown by `margin` on every side (Minkowski sum with a cube of half-side margin).
  Box Inflated(double margin) const {
    const Eigen::Vector3d m = Eigen::Vector3d::Constant(margin);
    return {lo - m, hi + m};
  }
  /// The eight corners, x varying fastest.
  std::array<Eigen::Vector3d, 8> Corners() const;
  /// The size along each axis [m].
  Eigen::Vector3d Size() const { return hi - lo; }
};

/// The axis-aligned bounds, in the target frame, of `box` (given in frame B) moved by X_AB.
Box TransformedBounds(const Pose& X_AB, const Box& box_B);

/// A pose from a position [m] and a unit quaternion (w, x, y, z); the quaternion is normalised.
/// @throws std::invalid_argument if the quaternion's norm is below 1e-9 or any value is not finite.
Pose PoseFromPositionQuaternion(const Eigen::Vector3d& position, const Eigen::Quaterniond& q);

/// A triangle mesh: vertex positions [m] in the part frame and faces as vertex index triples.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> faces;

  /// The axis-aligned bounds of the vertices. @throws std::invalid_argument if empty.
  Box Bounds() const;
  /// Checks indices and finiteness. @throws std::invalid_argument naming the first bad face
  /// or vertex.
  void Validate() const;
};

/// A closed box mesh (12 triangles, outward normals) centred at the origin with the given size.
TriangleMesh MakeBoxMesh(const Eigen::Vector3d& size);

/// The mesh with every vertex moved by X_AB.
TriangleMesh Transformed(const TriangleMesh& mesh, const Pose& X_AB);

/// Appends `other` to `mesh` (vertex indices shifted).
void Append(TriangleMesh& mesh, const TriangleMesh& other);

}  // namespace binpick::core
