#include "core/mesh_analysis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <span>
#include <tuple>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/ray_triangle.h"

namespace binpick::core {

using Eigen::Vector3d;

namespace {

// The two half-line directions of the inside test: skewed by about 1e-3 with components far
// from any ratio of small integers, so that a query on a regular grid does not run along a
// CAD mesh's edges.
const Vector3d kLineA = Vector3d(0.7071067e-3, 0.5773502e-3, 1).normalized();
const Vector3d kLineB = Vector3d(-0.4472135e-3, 0.8164965e-3, 1).normalized();
constexpr double kSkew = 1.1e-3;  // ≥ the xy drift of either line per metre of z

// The closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
Vector3d ClosestOnTriangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                           const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// Sums, over the tetrahedra of the origin and each face, the volume and the first and second
// moments of the enclosed region.
struct Moments {
  double volume = 0;
  Vector3d first = Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
};
Moments MeshMoments(const TriangleMesh& mesh) {
  Moments m;
  Eigen::Matrix3d k;
  k << 2, 1, 1, 1, 2, 1, 1, 1, 2;
  for (const Eigen::Vector3i& f : mesh.faces) {
    Eigen::Matrix3d a;
    a.col(0) = mesh.vertices[f[0]];
    a.col(1) = mesh.vertices[f[1]];
    a.col(2) = mesh.vertices[f[2]];
    const double det = a.determinant();
    m.volume += det / 6;
    m.first += det / 24 * (a.col(0) + a.col(1) + a.col(2));
    m.second += det / 120 * (a * k * a.transpose());
  }
  return m;
}

}  // namespace

MeshEdges CountEdges(const TriangleMesh& mesh, double weld) {
  BINPICK_THROW_UNLESS(weld > 0, "weld distance " << weld << " must be positive");
  // weld: vertices whose coordinates round to the same multiple of `weld` are one
  std::map<std::tuple<int64_t, int64_t, int64_t>, int> ids;
  std::vector<int> id(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vector3d& v = mesh.vertices[i];
    const auto key = std::make_tuple(std::llround(v.x() / weld), std::llround(v.y() / weld),
                                     std::llround(v.z() / weld));
    id[i] = ids.emplace(key, static_cast<int>(ids.size())).first->second;
  }
  // per undirected edge: the faces using it each way
  std::map<std::pair<int, int>, std::pair<int, int>> uses;
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int e = 0; e < 3; ++e) {
      const int a = id[f[e]], b = id[f[(e + 1) % 3]];
      if (a == b) continue;  // a degenerate face's collapsed edge
      auto& u = uses[{std::min(a, b), std::max(a, b)}];
      (a < b ? u.first : u.second) += 1;
    }
  }
  MeshEdges out;
  out.edges = static_cast<int>(uses.size());
  for (const auto& [edge, u] : uses) {
    const int n = u.first + u.second;
    if (n == 1) ++out.open;
    if (n > 2) ++out.non_manifold;
    if (n == 2 && u.first != 1) ++out.misoriented;
  }
  return out;
}

double MeshVolume(const TriangleMesh& mesh) { return MeshMoments(mesh).volume; }

Vector3d MeshCentroid(const TriangleMesh& mesh) {
  const Moments m = MeshMoments(mesh);
  BINPICK_THROW_UNLESS(std::abs(m.volume) > 0, "the mesh encloses no volume");
  return m.first / m.volume;
}

MeshInsideTest::MeshInsideTest(const TriangleMesh& mesh) : mesh_(&mesh) {
  BINPICK_THROW_UNLESS(!mesh.faces.empty(), "the mesh has no triangles");
  bounds_ = mesh.Bounds();
  const Vector3d size = bounds_.Size();
  const double margin = kSkew * (size.z() + 1e-6) * 2;
  bounds_ = bounds_.Inflated(margin);
  const int n = std::clamp(static_cast<int>(std::sqrt(mesh.faces.size() / 4.0)), 1, 128);
  nx_ = ny_ = n;
  cell_x_ = (bounds_.hi.x() - bounds_.lo.x()) / nx_;
  cell_y_ = (bounds_.hi.y() - bounds_.lo.y()) / ny_;
  cells_.assign(static_cast<std::size_t>(nx_) * ny_, {});
  for (std::size_t t = 0; t < mesh.faces.size(); ++t) {
    Box b{Vector3d::Constant(1e300), Vector3d::Constant(-1e300)};
    for (int c = 0; c < 3; ++c) {
      b.lo = b.lo.cwiseMin(mesh.vertices[mesh.faces[t][c]]);
      b.hi = b.hi.cwiseMax(mesh.vertices[mesh.faces[t][c]]);
    }
    // a skewed line through a query drifts by at most kSkew per metre of z over the mesh
    b = b.Inflated(margin);
    const int i0 = std::clamp(static_cast<int>((b.lo.x() - bounds_.lo.x()) / cell_x_), 0, nx_ - 1);
    const int i1 = std::clamp(static_cast<int>((b.hi.x() - bounds_.lo.x()) / cell_x_), 0, nx_ - 1);
    const int j0 = std::clamp(static_cast<int>((b.lo.y() - bounds_.lo.y()) / cell_y_), 0, ny_ - 1);
    const int j1 = std::clamp(static_cast<int>((b.hi.y() - bounds_.lo.y()) / cell_y_), 0, ny_ - 1);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) cells_[i + nx_ * j].push_back(static_cast<int>(t));
    }
  }
}

int MeshInsideTest::Crossings(const Vector3d& p, const Vector3d& d, bool down) const {
  const int i = std::clamp(static_cast<int>((p.x() - bounds_.lo.x()) / cell_x_), 0, nx_ - 1);
  const int j = std::clamp(static_cast<int>((p.y() - bounds_.lo.y()) / cell_y_), 0, ny_ - 1);
  int n = 0;
  for (int t : cells_[i + nx_ * j]) {
    const Eigen::Vector3i& f = mesh_->faces[t];
    const Vector3d& a = mesh_->vertices[f[0]];
    const double hit = RayTriangle(p, down ? Vector3d(-d) : d, a, mesh_->vertices[f[1]] - a,
                                   mesh_->vertices[f[2]] - a);
    n += hit > 0;
  }
  return n;
}

bool MeshInsideTest::Inside(const Vector3d& p) const {
  if (!bounds_.Contains(p)) return false;
  const int votes = Crossings(p, kLineA, false) % 2 + Crossings(p, kLineA, true) % 2 +
                    Crossings(p, kLineB, false) % 2;
  return votes >= 2;
}

MeshDistance::MeshDistance(const TriangleMesh& mesh) : mesh_(&mesh) {
  BINPICK_THROW_UNLESS(!mesh.faces.empty(), "the mesh has no triangles");
  bounds_.reserve(mesh.faces.size());
  for (const Eigen::Vector3i& f : mesh.faces) {
    Box b{mesh.vertices[f[0]], mesh.vertices[f[0]]};
    for (int c = 1; c < 3; ++c) {
      b.lo = b.lo.cwiseMin(mesh.vertices[f[c]]);
      b.hi = b.hi.cwiseMax(mesh.vertices[f[c]]);
    }
    bounds_.push_back(b);
  }
}

double MeshDistance::To(const Vector3d& p) const {
  double best2 = 1e300;
  for (std::size_t t = 0; t < bounds_.size(); ++t) {
    // the distance to the triangle's bounds is a lower bound of the distance to it
    const Vector3d gap = (bounds_[t].lo - p).cwiseMax(p - bounds_[t].hi).cwiseMax(0.0);
    if (gap.squaredNorm() >= best2) continue;
    const Eigen::Vector3i& f = mesh_->faces[t];
    const Vector3d q =
        ClosestOnTriangle(p, mesh_->vertices[f[0]], mesh_->vertices[f[1]], mesh_->vertices[f[2]]);
    best2 = std::min(best2, (q - p).squaredNorm());
  }
  return std::sqrt(best2);
}

std::vector<Vector3d> SampleSurface(const TriangleMesh& mesh, int n, Rng& rng) {
  BINPICK_THROW_UNLESS(n >= 0, "sample count " << n << " must be at least 0");
  std::vector<double> cumulative;
  cumulative.reserve(mesh.faces.size());
  double total = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Vector3d& a = mesh.vertices[f[0]];
    total += 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
    cumulative.push_back(total);
  }
  BINPICK_THROW_UNLESS(total > 0, "the mesh has no area");
  std::vector<Vector3d> points;
  points.reserve(n);
  for (int s = 0; s < n; ++s) {
    const double at = UniformReal(rng, 0, total);
    const std::size_t t = std::min<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), at) - cumulative.begin(),
        cumulative.size() - 1);
    double u = UniformUnit(rng), v = UniformUnit(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3i& f = mesh.faces[t];
    const Vector3d& a = mesh.vertices[f[0]];
    points.push_back(a + u * (mesh.vertices[f[1]] - a) + v * (mesh.vertices[f[2]] - a));
  }
  return points;
}

namespace {

SymmetryEvidence MeasureRotations(const TriangleMesh& mesh, const Vector3d& point,
                                  const Vector3d& axis, std::span<const double> degrees,
                                  int samples, Rng& rng) {
  BINPICK_THROW_UNLESS(axis.norm() > 1e-12, "a symmetry axis must not be zero");
  SymmetryEvidence e;
  e.axis = axis.normalized();
  e.point = point;
  for (const Vector3d& v : mesh.vertices) {
    const Vector3d r = v - point;
    e.radius = std::max(e.radius, (r - r.dot(e.axis) * e.axis).norm());
  }
  e.tolerance = std::max(2e-5, 0.02 * e.radius);
  const std::vector<Vector3d> on = SampleSurface(mesh, samples, rng);
  const MeshDistance distance(mesh);
  e.samples = samples;
  e.rotations = static_cast<int>(degrees.size());
  for (double deg : degrees) {
    const Eigen::AngleAxisd turn(deg * std::numbers::pi / 180, e.axis);
    for (const Vector3d& p : on) {
      e.max_deviation = std::max(e.max_deviation, distance.To(point + turn * (p - point)));
    }
  }
  return e;
}

}  // namespace

SymmetryEvidence MeasureSymmetry(const TriangleMesh& mesh, const Vector3d& point,
                                 const Vector3d& axis, int samples, Rng& rng) {
  // none of these is a multiple of 360°/n for n ≤ 12, so a part with only an n-fold symmetry
  // (a hexagon, a square) does not pass for one of revolution
  static constexpr double kDegrees[] = {23, 61, 97, 151, 199, 263, 311};
  return MeasureRotations(mesh, point, axis, kDegrees, samples, rng);
}

SymmetryEvidence MeasureHalfTurn(const TriangleMesh& mesh, const Vector3d& point,
                                 const Vector3d& axis, int samples, Rng& rng) {
  static constexpr double kHalf[] = {180};
  SymmetryEvidence e = MeasureRotations(mesh, point, axis, kHalf, samples, rng);
  // the tolerance of the part's own axis: the half turn's axis sees the part's length
  const Box b = mesh.Bounds();
  e.tolerance = std::max(2e-5, 0.01 * (b.hi - b.lo).norm());
  return e;
}

SymmetryEvidence FindSymmetryAxis(const TriangleMesh& mesh, int samples, Rng& rng) {
  const Moments m = MeshMoments(mesh);
  BINPICK_THROW_UNLESS(std::abs(m.volume) > 0, "the mesh encloses no volume");
  const Vector3d c = m.first / m.volume;
  const Eigen::Matrix3d spread = m.second / m.volume - c * c.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(spread);
  std::optional<SymmetryEvidence> best;
  const Rng start = rng;
  for (int a = 0; a < 3; ++a) {
    rng = start;  // every axis measured on the same samples
    Rng& each = rng;
    SymmetryEvidence e = MeasureSymmetry(mesh, c, eig.eigenvectors().col(a), samples, each);
    // a canonical sign: the largest component positive
    int big = 0;
    e.axis.cwiseAbs().maxCoeff(&big);
    if (e.axis[big] < 0) e.axis = -e.axis;
    if (!best || e.max_deviation / e.tolerance < best->max_deviation / best->tolerance) best = e;
  }
  return *best;
}

int VoxelGrid::Count() const {
  return static_cast<int>(std::count(filled.begin(), filled.end(), 1));
}

VoxelGrid Voxelise(const TriangleMesh& mesh, double size, bool whole) {
  BINPICK_THROW_UNLESS(size > 0 && std::isfinite(size),
                       "voxel size " << size << " must be positive");
  const Box b = mesh.Bounds();
  VoxelGrid g;
  g.size = size;
  const Vector3d extent = b.Size();
  g.nx = std::max(1, static_cast<int>(std::ceil(extent.x() / size)));
  g.ny = std::max(1, static_cast<int>(std::ceil(extent.y() / size)));
  g.nz = std::max(1, static_cast<int>(std::ceil(extent.z() / size)));
  const double cells = static_cast<double>(g.nx) * g.ny * g.nz;
  BINPICK_THROW_UNLESS(cells <= 8e6, "voxel size " << size << " m makes " << cells
                                                   << " voxels of the mesh (at most 8 million)");
  // the grid centred on the bounds
  g.origin = 0.5 * (b.lo + b.hi) - 0.5 * size * Vector3d(g.nx, g.ny, g.nz);
  g.filled.assign(static_cast<std::size_t>(cells), 0);
  const MeshInsideTest inside(mesh);
  for (int k = 0; k < g.nz; ++k) {
    for (int j = 0; j < g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        const Vector3d p = g.origin + size * Vector3d(i + 0.5, j + 0.5, k + 0.5);
        bool in = inside.Inside(p);
        for (int c = 0; whole && in && c < 8; ++c) {
          const Vector3d corner(c & 1 ? 0.4995 : -0.4995, c & 2 ? 0.4995 : -0.4995,
                                c & 4 ? 0.4995 : -0.4995);
          in = inside.Inside(p + size * corner);
        }
        g.filled[g.Index(i, j, k)] = in ? 1 : 0;
      }
    }
  }
  return g;
}

namespace {

// Voxel index bounds of a box, inclusive.
struct VoxelBox {
  Eigen::Vector3i lo, hi;
  int64_t Volume() const {
    const Eigen::Vector3i n = hi - lo + Eigen::Vector3i::Ones();
    return static_cast<int64_t>(n.x()) * n.y() * n.z();
  }
};

// True when every voxel of the slab of `b` at `axis` = `at` is filled and unclaimed.
bool SlabFree(const VoxelGrid& g, const std::vector<char>& taken, const VoxelBox& b, int axis,
              int at) {
  const int n[3] = {g.nx, g.ny, g.nz};
  if (at < 0 || at >= n[axis]) return false;
  Eigen::Vector3i lo = b.lo, hi = b.hi;
  lo[axis] = hi[axis] = at;
  for (int k = lo.z(); k <= hi.z(); ++k) {
    for (int j = lo.y(); j <= hi.y(); ++j) {
      for (int i = lo.x(); i <= hi.x(); ++i) {
        const int v = g.Index(i, j, k);
        if (!g.filled[v] || taken[v]) return false;
      }
    }
  }
  return true;
}

// The box grown from a seed voxel along each axis in `order`, as far as it stays free.
VoxelBox Grow(const VoxelGrid& g, const std::vector<char>& taken, const Eigen::Vector3i& seed,
              const int (&order)[3]) {
  VoxelBox b{seed, seed};
  for (int axis : order) {
    while (SlabFree(g, taken, b, axis, b.lo[axis] - 1)) --b.lo[axis];
    while (SlabFree(g, taken, b, axis, b.hi[axis] + 1)) ++b.hi[axis];
  }
  return b;
}

}  // namespace

namespace {

// Cuts `b` back so that it no longer overlaps `other`, along the axis where that takes least.
void CutBack(Box& b, const Box& other) {
  int best_axis = -1;
  double best = 1e300;
  bool from_hi = false;
  for (int k = 0; k < 3; ++k) {
    const double overlap = std::min(b.hi[k], other.hi[k]) - std::max(b.lo[k], other.lo[k]);
    if (overlap <= 1e-12) return;  // apart along this axis: no overlap at all
    // cut the side of b that reaches into other
    const double cut_hi = b.hi[k] - other.lo[k], cut_lo = other.hi[k] - b.lo[k];
    const double cut = std::min(cut_hi, cut_lo);
    if (cut < best) best = cut, best_axis = k, from_hi = cut_hi <= cut_lo;
  }
  if (from_hi) {
    b.hi[best_axis] = other.lo[best_axis];
  } else {
    b.lo[best_axis] = other.hi[best_axis];
  }
}

}  // namespace

std::vector<Box> DecomposeIntoBoxes(
    const VoxelGrid& grid, int max_boxes, double min_fraction,
    const std::function<void(Box&, const std::vector<Box>&)>& refine) {
  BINPICK_THROW_UNLESS(max_boxes >= 1, "max boxes " << max_boxes << " must be at least 1");
  BINPICK_THROW_UNLESS(min_fraction >= 0 && min_fraction < 1,
                       "min fraction " << min_fraction << " must be in [0, 1)");
  const int total = grid.Count();
  std::vector<char> taken(grid.filled.size(), 0);
  std::vector<Box> boxes;
  static constexpr int kOrders[3][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}};
  while (static_cast<int>(boxes.size()) < max_boxes) {
    std::vector<int> free;
    for (std::size_t v = 0; v < taken.size(); ++v) {
      if (grid.filled[v] && !taken[v]) free.push_back(static_cast<int>(v));
    }
    if (free.empty()) break;
    const std::size_t seeds = std::min<std::size_t>(256, free.size());
    std::optional<VoxelBox> best;
    for (std::size_t s = 0; s < seeds; ++s) {
      const int v = free[s * free.size() / seeds];
      const Eigen::Vector3i seed(v % grid.nx, (v / grid.nx) % grid.ny, v / (grid.nx * grid.ny));
      for (const auto& order : kOrders) {
        const VoxelBox b = Grow(grid, taken, seed, order);
        if (!best || b.Volume() > best->Volume()) best = b;
      }
    }
    if (static_cast<double>(best->Volume()) < min_fraction * total) break;
    Box box{grid.origin + grid.size * best->lo.cast<double>(),
            grid.origin + grid.size * (best->hi + Eigen::Vector3i::Ones()).cast<double>()};
    for (const Box& other : boxes) CutBack(box, other);
    if (refine) refine(box, boxes);
    for (int k = best->lo.z(); k <= best->hi.z(); ++k) {
      for (int j = best->lo.y(); j <= best->hi.y(); ++j) {
        for (int i = best->lo.x(); i <= best->hi.x(); ++i) taken[grid.Index(i, j, k)] = 1;
      }
    }
    // and every voxel whose centre the refined box holds
    for (int k = 0; k < grid.nz; ++k) {
      for (int j = 0; j < grid.ny; ++j) {
        for (int i = 0; i < grid.nx; ++i) {
          const Vector3d c = grid.origin + grid.size * Vector3d(i + 0.5, j + 0.5, k + 0.5);
          if (box.Contains(c)) taken[grid.Index(i, j, k)] = 1;
        }
      }
    }
    if ((box.Size().array() > 1e-9).all()) boxes.push_back(box);
  }
  return boxes;
}

}  // namespace binpick::core
