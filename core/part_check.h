#pragma once
/// @file
/// A part made from a CAD mesh, and the checks every part passes before binpick picks it:
/// `binpick part new` builds a PartModel with MakePartFromMesh, `binpick part check` and
/// `part new` report CheckPart's findings. Lengths in metres, in the part frame O.

#include <optional>
#include <string>
#include <vector>

#include "core/bin_model.h"
#include "core/mesh_analysis.h"
#include "core/part_model.h"

namespace binpick::core {

/// One line about a part, naming the value it is about.
struct PartFinding {
  /// An error refuses the part; a warning is a choice a user may make knowingly; a note is a
  /// figure.
  enum class Level { kError, kWarning, kNote };
  Level level = Level::kNote;
  std::string text;
};

/// Measured properties of a part, as the checks found them.
struct PartFigures {
  Box bounds;                ///< the mesh's bounds in O [m]
  double mesh_volume = 0;    ///< enclosed by the mesh [m³] (signed)
  double pieces_volume = 0;  ///< Σ piece volumes [m³]
  MeshEdges edges;           ///< after welding at 1e-7 m
  /// The declared axis measured, or, when none is declared, the best principal axis.
  std::optional<SymmetryEvidence> symmetry;
  /// With a symmetry axis (declared, or found when none is): the half turn end over end.
  std::optional<SymmetryEvidence> flip;
  std::vector<double> piece_outside;  ///< per piece, the fraction of its volume outside the mesh
  double pieces_overlap = 0;          ///< volume inside two pieces or more [m³]
};

/// What CheckPart found.
struct PartReport {
  std::vector<PartFinding> findings;
  PartFigures figures;
  /// True when no finding is an error.
  bool Ok() const;
  /// Every finding of `level`.
  std::vector<std::string> Of(PartFinding::Level level) const;
};

/// Limits of the checks.
struct PartCheckOptions {
  BinModel bin;                ///< the part's largest extent must fit its inner width
  double min_extent = 0.004;   ///< smaller than the narrowest grasp section [m]
  double max_outside = 0.05;   ///< of a piece's volume outside the mesh
  double max_overlap = 0.01;   ///< of the smaller piece's volume inside another
  double min_coverage = 0.90;  ///< Σ piece volumes / mesh volume, warned below …
  double max_coverage = 1.05;  ///< … and above
  int samples_per_axis = 12;   ///< a piece's volume samples: this many along each axis
  int symmetry_samples = 256;  ///< surface points for the symmetry measurement
  uint64_t seed = 1;           ///< of the surface samples
};

/// Checks the part with its mesh: a size plausible for the bin (and whether the mesh looks like
/// millimetres or inches), a closed and outward-wound mesh (open, non-manifold and misoriented
/// edges counted), pieces that neither overlap nor leave the mesh, their volume against the
/// mesh's, the declared symmetry axis verified (through O's origin), and an undeclared one
/// proposed. @throws std::invalid_argument for a part without a mesh.
PartReport CheckPart(const PartModel& part, const PartCheckOptions& options = {});

/// How MakePartFromMesh made a part.
struct MadePart {
  PartModel part;
  /// The offset subtracted from the mesh's coordinates (after scaling) to put O at the centre
  /// of volume [m].
  Eigen::Vector3d moved_by = Eigen::Vector3d::Zero();
  SymmetryEvidence symmetry;  ///< the best principal axis measured
  /// With a symmetry axis: the half turn end over end measured (PartModel::symmetry_flip).
  std::optional<SymmetryEvidence> flip;
  std::string pieces_kind;  ///< "coaxial cylinders" or "voxel boxes"
  double voxel = 0;         ///< the voxel or slice size the pieces were made at [m]
};

/// Settings of MakePartFromMesh.
struct MakePartOptions {
  double scale = 1;  ///< metres per mesh unit: 1 (m), 0.001 (mm), 0.0254 (inch)
  double density = 2700;
  double friction = 0.8;
  /// The voxel edge [m]; 0: the largest extent / 64.
  double voxel = 0;
  int max_pieces = 24;
  uint64_t seed = 1;  ///< of the symmetry measurement's samples
};

/// A part from a mesh: scaled to metres, moved so that O is the centre of volume (axes as in the
/// mesh), its symmetry axis set when the mesh has one (SymmetryEvidence::Symmetric) and its
/// symmetry_flip when it also maps onto itself turned end over end, and
/// collision pieces inside the mesh: coaxial cylinders from the radius profile for a solid of
/// revolution, otherwise disjoint boxes of voxels whose corners are all inside the mesh.
/// @throws std::invalid_argument for an empty name, a non-positive scale or density, or a mesh
///   that encloses no volume.
MadePart MakePartFromMesh(const TriangleMesh& mesh, const std::string& name,
                          const MakePartOptions& options = {});

}  // namespace binpick::core
