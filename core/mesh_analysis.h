#pragma once
/// @file
/// What a part's mesh is made of, measured: its edges (is it closed?), its volume and centre of
/// volume, which points are inside it, how far a point is from its surface, whether it maps
/// onto itself under rotation about an axis, and a decomposition of its inside into boxes.
/// `binpick part new` and `binpick part check` (core/part_check.h) are built on these. Lengths
/// in metres, in the mesh's frame.

#include <functional>
#include <optional>
#include <vector>

#include "core/geometry.h"
#include "core/random.h"

namespace binpick::core {

/// The edges of a mesh after welding vertices that lie within `weld` of each other.
struct MeshEdges {
  int edges = 0;         ///< distinct undirected edges
  int open = 0;          ///< edges of one face only: holes in the surface
  int non_manifold = 0;  ///< edges of three faces or more
  /// Edges of two faces that run the same way in both: the faces disagree on which side is out.
  int misoriented = 0;
  bool Closed() const { return open == 0 && non_manifold == 0 && misoriented == 0; }
};
/// Counts the mesh's edges by kind. `weld` [m] > 0.
MeshEdges CountEdges(const TriangleMesh& mesh, double weld = 1e-7);

/// The signed volume enclosed by the mesh [m³]: positive when its faces wind counter-clockwise
/// seen from outside; meaningful for a closed mesh only.
double MeshVolume(const TriangleMesh& mesh);
/// The centre of the enclosed volume [m] (uniform density). @throws std::invalid_argument when
///   the volume is zero.
Eigen::Vector3d MeshCentroid(const TriangleMesh& mesh);

/// Point-in-mesh by ray parity for many queries: the triangles binned over the xy plane, three
/// half-lines from each query (up and down one slightly skewed line, up another), the majority
/// of their crossing parities. Exact for a closed mesh away from its surface; an open mesh gives
/// whatever its holes make of it.
class MeshInsideTest {
 public:
  explicit MeshInsideTest(const TriangleMesh& mesh);
  bool Inside(const Eigen::Vector3d& p) const;

 private:
  int Crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& d, bool down) const;
  const TriangleMesh* mesh_;
  Box bounds_;
  int nx_ = 1, ny_ = 1;
  double cell_x_ = 1, cell_y_ = 1;
  std::vector<std::vector<int>> cells_;  // triangle indices per xy cell, row-major in x
};

/// Distances to a mesh's surface.
class MeshDistance {
 public:
  explicit MeshDistance(const TriangleMesh& mesh);
  /// The distance from `p` to the closest point of any triangle [m].
  double To(const Eigen::Vector3d& p) const;

 private:
  const TriangleMesh* mesh_;
  std::vector<Box> bounds_;  // each triangle's bounds
};

/// `n` points on the mesh's surface, area-weighted, from `rng`.
std::vector<Eigen::Vector3d> SampleSurface(const TriangleMesh& mesh, int n, Rng& rng);

/// How far the mesh is from mapping onto itself under rotation about an axis.
struct SymmetryEvidence {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit direction
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< a point on the axis [m]
  /// The largest distance from a rotated surface sample to the surface [m], over every sample and
  /// rotation tried.
  double max_deviation = 0;
  double radius = 0;  ///< the largest distance of a vertex from the axis [m]
  int samples = 0;    ///< surface points
  int rotations = 0;  ///< angles tried, none a divisor of a full turn of low order
  /// The tolerance applied: 2 % of the radius (at least 0.02 mm) [m]; a faceted cylinder of 16
  /// sides deviates by 0.8 % of its radius, a hexagonal prism by 13 %.
  double tolerance = 0;
  bool Symmetric() const { return max_deviation <= tolerance; }
};
/// Rotates `samples` surface points of the mesh about the line (point, axis) by seven angles and
/// measures their distance to the surface. `axis` need not be unit; @throws
/// std::invalid_argument for a zero axis.
SymmetryEvidence MeasureSymmetry(const TriangleMesh& mesh, const Eigen::Vector3d& point,
                                 const Eigen::Vector3d& axis, int samples, Rng& rng);
/// As MeasureSymmetry, for a half turn about the line (point, axis) only: whether a part of
/// revolution maps onto itself turned end over end (`axis` perpendicular to its own). Its
/// tolerance is 1 % of the diagonal of the mesh's bounds.
SymmetryEvidence MeasureHalfTurn(const TriangleMesh& mesh, const Eigen::Vector3d& point,
                                 const Eigen::Vector3d& axis, int samples, Rng& rng);
/// The best of the three principal axes of inertia through the centre of volume (uniform
/// density), measured as MeasureSymmetry does; the caller reads Symmetric().
SymmetryEvidence FindSymmetryAxis(const TriangleMesh& mesh, int samples, Rng& rng);

/// The mesh's inside on a regular grid: voxel (i, j, k) has its centre at
/// origin + (i + ½, j + ½, k + ½)·size and is filled when that centre is inside (a whole grid:
/// and its eight corners, each pulled 0.1 % of an edge towards the centre).
struct VoxelGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< the grid's minimum corner [m]
  double size = 0;                                   ///< a voxel's edge [m]
  int nx = 0, ny = 0, nz = 0;
  std::vector<char> filled;  ///< nx·ny·nz, x fastest
  int Index(int i, int j, int k) const { return i + nx * (j + ny * k); }
  int Count() const;
};
/// Voxelises the closed mesh with edge `size` [m] > 0; `whole`: only voxels wholly inside.
/// @throws std::invalid_argument when the grid would exceed 8 million voxels.
VoxelGrid Voxelise(const TriangleMesh& mesh, double size, bool whole = false);

/// Boxes of filled voxels, disjoint, largest first: each the largest axis-aligned box of
/// still-unclaimed filled voxels grown from up to 256 seeds spread over them, until `max_boxes`
/// are found or the next would hold less than `min_fraction` of the filled voxels. Each box is cut
/// back where it overlaps one found before (along the axis of least overlap), then handed to
/// `refine` (may be empty) with the boxes found before it, which may move its faces as long as it
/// stays clear of them; the voxels whose centres it then holds are claimed. Returned in the grid's
/// frame.
std::vector<Box> DecomposeIntoBoxes(
    const VoxelGrid& grid, int max_boxes, double min_fraction,
    const std::function<void(Box&, const std::vector<Box>&)>& refine = {});

}  // namespace binpick::core
