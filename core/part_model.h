#pragma once
/// @file
/// A mechanical part as binpick knows it: a triangle mesh for the sensor, rendering and pose
/// estimation, and, for physics, an exact composition of convex primitives (MuJoCo collides a
/// mesh as its convex hull, so concave parts are built from pieces). Lengths in metres, in the
/// part frame O; mass in kilograms.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry.h"
#include "core/pose_error.h"

namespace binpick::core {

/// One convex collision piece of a part.
struct PartPiece {
  enum class Shape { kBox, kCylinder };
  Shape shape = Shape::kBox;
  /// Box: full edge lengths (x, y, z). Cylinder: (radius, radius, length), axis along the
  /// piece's z [m].
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Pose X_OP = Pose::Identity();  ///< the piece's centre frame in the part frame O

  /// The piece's volume [m³] (the exact primitive, not the faceted mesh).
  double Volume() const;
};

/// A constant description of a part. The pieces do not overlap, so the mass is density times
/// the sum of their volumes.
struct PartModel {
  std::string name;
  std::string description;        ///< one line for people
  TriangleMesh mesh;              ///< closed, outward normals, in O [m]
  std::vector<PartPiece> pieces;  ///< physics pieces in O
  double density = 2700;          ///< [kg/m³] (aluminium)
  double friction = 0.8;          ///< sliding friction coefficient against everything
  /// For a part of revolution: the unit axis in O, through O's origin, about which any rotation
  /// maps the part onto itself (poses are compared modulo it). Empty: no symmetry.
  std::optional<Eigen::Vector3d> symmetry_axis;
  /// With symmetry_axis: a half turn about an axis through O perpendicular to it maps the part
  /// onto itself too (a plain cylinder or a ring turned end over end; not a flanged shaft).
  bool symmetry_flip = false;
  /// The size of the grasp database `binpick plan-grasps` plans for the part unless told
  /// otherwise [grasps], in [1, 100000]: 170 (the paper's d = 172) by default, 1,000 for the
  /// L-bracket. A bracket lies flat in the bin, so most of its grasps put a finger into the floor
  /// or a wall: with 170, 8.5 % of 200 training-mode trials on fresh piles (seeds 110000…) found
  /// no grasp clear of the bin though every one of them had poses accepted; with 1,000, 5.5 %
  /// (docs/robot-cell.md#the-grasp-database-coregrasp_plannerh).
  int grasp_count = 170;

  /// The symmetry poses are compared modulo (pose_error.h).
  PartSymmetry Symmetry() const {
    PartSymmetry s;
    s.axis_O = symmetry_axis;
    s.end_flip = symmetry_axis.has_value() && symmetry_flip;
    return s;
  }
  /// density × Σ piece volumes [kg].
  double Mass() const;
  /// The centre of mass in O [m], from the pieces.
  Eigen::Vector3d CenterOfMass() const;
  /// Checks names, sizes, poses and the mesh. @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The parts binpick generates itself (assets/parts is written from these by
/// `binpick make-assets`): "l_bracket" and "flanged_shaft".
std::vector<std::string> BuiltInPartNames();
/// One built-in part. @throws std::invalid_argument for an unknown name (the message lists the
///   known ones).
PartModel MakeBuiltInPart(std::string_view name);

/// The JSON text of a part without its mesh (format "binpick-part", docs/formats.md); the mesh
/// lives in the file named by `mesh_file`.
std::string PartModelToJson(const PartModel& part, std::string_view mesh_file);
/// Parses the JSON written by PartModelToJson; the mesh is left empty and the mesh file name is
/// stored in `mesh_file`. @throws std::invalid_argument naming the bad field.
PartModel ParsePartModelJson(std::string_view json_text, std::string* mesh_file);

}  // namespace binpick::core
