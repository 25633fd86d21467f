#include "core/part_check.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/error.h"

namespace binpick::core {

using Eigen::Vector3d;

namespace {

std::string Mm(double metres) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(metres < 0.01 ? 2 : 1) << metres * 1000 << " mm";
  return s.str();
}

std::string Percent(double fraction) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(fraction < 0.1 ? 1 : 0) << fraction * 100 << " %";
  return s.str();
}

std::string Cm3(double m3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << m3 * 1e6 << " cm³";
  return s.str();
}

std::string Vec(Vector3d v, int digits = 3) {
  for (int i = 0; i < 3; ++i) {
    if (std::abs(v[i]) < 0.5 * std::pow(10.0, -digits)) v[i] = 0;  // no "-0.000"
  }
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << "(" << v.x() << ", " << v.y() << ", " << v.z()
    << ")";
  return s.str();
}

std::string PieceName(const PartPiece& p, std::size_t i) {
  std::ostringstream s;
  s << "piece " << i << " (";
  if (p.shape == PartPiece::Shape::kBox) {
    s << "box " << Mm(p.size.x()) << " x " << Mm(p.size.y()) << " x " << Mm(p.size.z());
  } else {
    s << "cylinder r " << Mm(p.size.x()) << ", " << Mm(p.size.z()) << " long";
  }
  s << " at " << Vec(p.X_OP.translation() * 1000, 1) << " mm)";
  return s.str();
}

bool InPiece(const PartPiece& p, const Vector3d& p_O) {
  const Vector3d q = p.X_OP.inverse() * p_O;
  if (p.shape == PartPiece::Shape::kBox) return (q.cwiseAbs().array() < 0.5 * p.size.array()).all();
  return q.head<2>().squaredNorm() < p.size.x() * p.size.x() && std::abs(q.z()) < 0.5 * p.size.z();
}

// `m` samples a side at cell centres of the piece's bounding box, those inside the piece, in O
std::vector<Vector3d> PieceSamples(const PartPiece& p, int m) {
  std::vector<Vector3d> out;
  const Vector3d half = p.shape == PartPiece::Shape::kBox
                            ? Vector3d(0.5 * p.size)
                            : Vector3d(p.size.x(), p.size.x(), 0.5 * p.size.z());
  for (int k = 0; k < m; ++k) {
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < m; ++i) {
        const Vector3d u =
            (Vector3d(i, j, k) + Vector3d::Constant(0.5)) / m * 2 - Vector3d::Ones();  // in (−1, 1)
        const Vector3d q = u.cwiseProduct(half);
        if (p.shape == PartPiece::Shape::kCylinder && q.head<2>().norm() >= p.size.x()) continue;
        out.push_back(p.X_OP * q);
      }
    }
  }
  return out;
}

void Add(PartReport& r, PartFinding::Level level, std::string text) {
  r.findings.push_back({level, std::move(text)});
}

void CheckSize(const PartModel& part, const PartCheckOptions& o, PartReport& r) {
  const Vector3d size = r.figures.bounds.Size();
  const double largest = size.maxCoeff();
  const double room = std::min(o.bin.inner_x, o.bin.inner_y);
  const auto fits = [&](double scale) {
    return largest * scale >= o.min_extent && largest * scale <= room;
  };
  std::string hint;
  if (!fits(1) && fits(0.001)) hint = ": it looks like millimetres (binpick part new --units mm)";
  if (!fits(1) && hint.empty() && fits(0.0254)) {
    hint = ": it looks like inches (binpick part new --units inch)";
  }
  if (largest > room) {
    Add(r, PartFinding::Level::kError,
        "size " + Mm(size.x()) + " x " + Mm(size.y()) + " x " + Mm(size.z()) +
            " is larger than the bin's inner width of " + Mm(room) + hint);
  } else if (largest < o.min_extent) {
    Add(r, PartFinding::Level::kError,
        "size " + Mm(size.x()) + " x " + Mm(size.y()) + " x " + Mm(size.z()) +
            " is smaller than the narrowest section a finger grasps, " + Mm(o.min_extent) + hint);
  }
  (void)part;
}

void CheckMesh(const PartModel& part, PartReport& r) {
  const MeshEdges& e = r.figures.edges;
  if (e.open > 0 || e.non_manifold > 0 || e.misoriented > 0) {
    Add(r, PartFinding::Level::kError,
        "mesh is not closed: " + std::to_string(e.open) + " open, " +
            std::to_string(e.non_manifold) + " non-manifold and " + std::to_string(e.misoriented) +
            " misoriented edges of " + std::to_string(e.edges) +
            " (inside, volume and mass are then undefined; close it in the CAD tool)");
  }
  if (r.figures.mesh_volume <= 0) {
    Add(r, PartFinding::Level::kError,
        "mesh volume " + Cm3(r.figures.mesh_volume) +
            " is not positive: its faces wind inward (flip the normals)");
  }
  (void)part;
}

void CheckPieces(const PartModel& part, const PartCheckOptions& o, const MeshInsideTest& inside,
                 PartReport& r) {
  std::vector<std::vector<Vector3d>> samples;
  for (std::size_t i = 0; i < part.pieces.size(); ++i) {
    const PartPiece& p = part.pieces[i];
    samples.push_back(PieceSamples(p, o.samples_per_axis));
    const auto& s = samples.back();
    const auto out =
        std::count_if(s.begin(), s.end(), [&](const Vector3d& q) { return !inside.Inside(q); });
    const double fraction = s.empty() ? 0 : static_cast<double>(out) / s.size();
    r.figures.piece_outside.push_back(fraction);
    if (fraction > o.max_outside) {
      Add(r, PartFinding::Level::kError,
          PieceName(p, i) + " is " + Percent(fraction) + " outside the mesh (at most " +
              Percent(o.max_outside) + "): the simulated part would be another shape");
    }
  }
  for (std::size_t a = 0; a < part.pieces.size(); ++a) {
    for (std::size_t b = a + 1; b < part.pieces.size(); ++b) {
      const auto& s = samples[a];
      const auto in = std::count_if(s.begin(), s.end(),
                                    [&](const Vector3d& q) { return InPiece(part.pieces[b], q); });
      if (in == 0 || s.empty()) continue;
      const double overlap = part.pieces[a].Volume() * static_cast<double>(in) / s.size();
      r.figures.pieces_overlap += overlap;
      const double smaller = std::min(part.pieces[a].Volume(), part.pieces[b].Volume());
      if (overlap > o.max_overlap * smaller) {
        Add(r, PartFinding::Level::kError,
            "pieces " + std::to_string(a) + " and " + std::to_string(b) + " overlap by " +
                Cm3(overlap) + " (" + Percent(overlap / smaller) +
                " of the smaller): the mass counts the overlap twice");
      }
    }
  }
  const double coverage =
      r.figures.mesh_volume > 0 ? r.figures.pieces_volume / r.figures.mesh_volume : 0;
  if (r.figures.mesh_volume > 0 && (coverage < o.min_coverage || coverage > o.max_coverage)) {
    Add(r, PartFinding::Level::kWarning,
        "the pieces hold " + Percent(coverage) + " of the mesh's volume (" +
            Cm3(r.figures.pieces_volume) + " of " + Cm3(r.figures.mesh_volume) +
            "): the simulated part's mass and contacts differ by as much");
  }
}

// Any unit vector perpendicular to `a`.
Vector3d Perpendicular(const Vector3d& a) {
  return (std::abs(a.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY()).cross(a).normalized();
}

void CheckFlip(const PartModel& part, const PartCheckOptions& o, const Vector3d& axis,
               PartReport& r) {
  Rng rng(o.seed + 1);
  const SymmetryEvidence f =
      MeasureHalfTurn(part.mesh, Vector3d::Zero(), Perpendicular(axis), o.symmetry_samples, rng);
  r.figures.flip = f;
  if (part.symmetry_flip && !f.Symmetric()) {
    Add(r, PartFinding::Level::kError,
        "symmetry_flip: turned end over end, the surface moves up to " + Mm(f.max_deviation) +
            " (at most " + Mm(f.tolerance) + "): the part's two ends differ");
  }
  if (!part.symmetry_flip && f.Symmetric()) {
    Add(r, PartFinding::Level::kWarning,
        "no symmetry_flip, but the mesh maps onto itself turned end over end (within " +
            Mm(f.max_deviation) +
            "): declare \"symmetry_flip\": true, or pose estimation calls its poses ambiguous");
  }
}

void CheckSymmetry(const PartModel& part, const PartCheckOptions& o, PartReport& r) {
  Rng rng(o.seed);
  if (part.symmetry_axis) {
    const SymmetryEvidence e =
        MeasureSymmetry(part.mesh, Vector3d::Zero(), *part.symmetry_axis, o.symmetry_samples, rng);
    r.figures.symmetry = e;
    if (!e.Symmetric()) {
      Add(r, PartFinding::Level::kError,
          "symmetry_axis " + Vec(e.axis) +
              " does not map the mesh onto itself: rotated about it "
              "through O, the surface moves up to " +
              Mm(e.max_deviation) + " (at most " + Mm(e.tolerance) +
              "); poses would be compared modulo a symmetry the part lacks");
      return;
    }
    CheckFlip(part, o, e.axis, r);
    return;
  }
  if (r.figures.mesh_volume <= 0) return;
  const SymmetryEvidence e = FindSymmetryAxis(part.mesh, o.symmetry_samples, rng);
  r.figures.symmetry = e;
  if (!e.Symmetric()) return;
  const Vector3d off = -e.point;  // O seen from the axis's point
  const bool through_origin = (off - off.dot(e.axis) * e.axis).norm() <= e.tolerance;
  Add(r, PartFinding::Level::kWarning,
      "no symmetry_axis, but the mesh maps onto itself under rotation about " + Vec(e.axis) +
          (through_origin ? "" : " through " + Vec(e.point * 1000, 1) + " mm") + " (within " +
          Mm(e.max_deviation) + " over " + std::to_string(e.rotations) + " rotations of " +
          std::to_string(e.samples) + " surface points): declare it" +
          (through_origin ? "" : " after moving O onto it (binpick part new does)") +
          ", or pose estimation calls its poses ambiguous");
}

}  // namespace

bool PartReport::Ok() const {
  return std::none_of(findings.begin(), findings.end(),
                      [](const PartFinding& f) { return f.level == PartFinding::Level::kError; });
}

std::vector<std::string> PartReport::Of(PartFinding::Level level) const {
  std::vector<std::string> out;
  for (const PartFinding& f : findings) {
    if (f.level == level) out.push_back(f.text);
  }
  return out;
}

PartReport CheckPart(const PartModel& part, const PartCheckOptions& o) {
  BINPICK_THROW_UNLESS(!part.mesh.faces.empty(), "part '" << part.name << "' has no mesh");
  PartReport r;
  r.figures.bounds = part.mesh.Bounds();
  r.figures.mesh_volume = MeshVolume(part.mesh);
  r.figures.edges = CountEdges(part.mesh);
  for (const PartPiece& p : part.pieces) r.figures.pieces_volume += p.Volume();
  CheckSize(part, o, r);
  CheckMesh(part, r);
  const MeshInsideTest inside(part.mesh);
  CheckPieces(part, o, inside, r);
  CheckSymmetry(part, o, r);
  const Vector3d size = r.figures.bounds.Size();
  std::ostringstream mass;
  mass << std::fixed << std::setprecision(1) << part.Mass() * 1000 << " g";
  Add(r, PartFinding::Level::kNote,
      "size " + Mm(size.x()) + " x " + Mm(size.y()) + " x " + Mm(size.z()) + ", mesh volume " +
          Cm3(r.figures.mesh_volume) + ", " + std::to_string(part.pieces.size()) +
          " pieces holding " + Cm3(r.figures.pieces_volume) + ", mass " + mass.str() +
          " at density " + std::to_string(static_cast<int>(std::lround(part.density))) + " kg/m³");
  return r;
}

namespace {

// The radius of the largest disc about the axis (frame R: z along it) inside the mesh at both
// faces of the slice [z0, z1], measured along four directions in steps of `step`; −1 when the
// axis itself is outside (a bore, or the slice beyond a pointed end).
double SliceRadius(const MeshInsideTest& inside, const Pose& X_OR, double z0, double z1,
                   double step, double reach) {
  double r = -1;
  for (double rho = 0; rho <= reach; rho += step) {
    for (double z : {z0 + 0.01 * (z1 - z0), z1 - 0.01 * (z1 - z0)}) {
      for (const Eigen::Vector2d& dir : {Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1),
                                         Eigen::Vector2d(-1, 0), Eigen::Vector2d(0, -1)}) {
        if (!inside.Inside(X_OR * Vector3d(rho * dir.x(), rho * dir.y(), z))) return r;
      }
    }
    r = rho;
  }
  return r;
}

// Coaxial cylinders from the radius profile of a solid of revolution about `axis` through O;
// empty when the axis runs outside the mesh somewhere (a bore: not a stack of discs).
std::vector<PartPiece> RevolutionPieces(const TriangleMesh& mesh, const Vector3d& axis,
                                        double radius, int max_pieces) {
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis);
  Pose X_OR = Pose::Identity();
  X_OR.linear() = q.toRotationMatrix();
  double lo = 1e300, hi = -1e300;
  for (const Vector3d& v : mesh.vertices)
    lo = std::min(lo, v.dot(axis)), hi = std::max(hi, v.dot(axis));
  constexpr int kSlices = 200;
  const double t = (hi - lo) / kSlices;
  const MeshInsideTest inside(mesh);
  std::vector<double> r(kSlices);
  for (int i = 0; i < kSlices; ++i) {
    r[i] = SliceRadius(inside, X_OR, lo + i * t, lo + (i + 1) * t, radius / 200, radius * 1.01);
  }
  // the axis outside anywhere but at the two ends: a bore or a ring, not a stack of discs
  int first = 0, last = kSlices - 1;
  while (first < kSlices && r[first] < 0) ++first;
  while (last >= 0 && r[last] < 0) --last;
  if (first > last) return {};
  for (int i = first; i <= last; ++i) {
    if (r[i] < 0) return {};
  }
  for (double tol = std::max(0.0003, 0.02 * radius);; tol *= 1.5) {
    std::vector<PartPiece> pieces;
    for (int i = first; i <= last;) {
      double run_lo = r[i], run_hi = r[i];
      int j = i + 1;
      while (j <= last && std::max(run_hi, r[j]) - std::min(run_lo, r[j]) <= tol) {
        run_lo = std::min(run_lo, r[j]), run_hi = std::max(run_hi, r[j]);
        ++j;
      }
      if (run_lo >= 0.0003) {  // a pointed end's last slices hold no piece worth simulating
        PartPiece p;
        p.shape = PartPiece::Shape::kCylinder;
        p.size = Vector3d(run_lo, run_lo, (j - i) * t);
        p.X_OP = X_OR;
        p.X_OP.translation() = axis * (lo + 0.5 * (i + j) * t);
        pieces.push_back(p);
      }
      i = j;
    }
    if (static_cast<int>(pieces.size()) <= max_pieces) return pieces;
  }
}

// True when a 7 x 7 grid of points on the face of `b` at `side` of `axis` is inside the mesh.
bool FaceInside(const MeshInsideTest& inside, const Box& b, int axis, int side) {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j) {
      Vector3d p;
      p[axis] = side > 0 ? b.hi[axis] : b.lo[axis];
      p[u] = b.lo[u] + (0.001 + 0.998 * i / 6) * (b.hi[u] - b.lo[u]);
      p[v] = b.lo[v] + (0.001 + 0.998 * j / 6) * (b.hi[v] - b.lo[v]);
      if (!inside.Inside(p)) return false;
    }
  }
  return true;
}

bool Overlap(const Box& a, const Box& b) {
  for (int k = 0; k < 3; ++k) {
    if (a.lo[k] >= b.hi[k] - 1e-12 || b.lo[k] >= a.hi[k] - 1e-12) return false;
  }
  return true;
}

// Pushes each face of `box` out by up to one voxel while it stays inside the mesh and clear of
// the boxes found before it: a voxel grid that does not line up with the part's faces leaves a
// gap of up to a voxel at each, which this closes to the bisection's 1/1024 of a voxel.
void ExpandBox(Box& box, const std::vector<Box>& others, const MeshInsideTest& inside,
               double voxel) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side : {-1, 1}) {
      double lo = 0, hi = voxel;
      for (int iter = 0; iter < 10; ++iter) {
        const double mid = 0.5 * (lo + hi);
        Box t = box;
        (side > 0 ? t.hi[axis] : t.lo[axis]) += side * mid;
        bool ok = FaceInside(inside, t, axis, side);
        for (std::size_t c = 0; ok && c < others.size(); ++c) ok = !Overlap(t, others[c]);
        (ok ? lo : hi) = mid;
      }
      (side > 0 ? box.hi[axis] : box.lo[axis]) += side * lo;
    }
  }
}

std::vector<PartPiece> BoxPieces(const TriangleMesh& mesh, double voxel, int max_pieces) {
  const VoxelGrid grid = Voxelise(mesh, voxel, /*whole=*/true);
  const MeshInsideTest inside(mesh);
  const std::vector<Box> boxes = DecomposeIntoBoxes(
      grid, max_pieces, 0.002,
      [&](Box& b, const std::vector<Box>& before) { ExpandBox(b, before, inside, voxel); });
  std::vector<PartPiece> pieces;
  for (const Box& b : boxes) {
    PartPiece p;
    p.shape = PartPiece::Shape::kBox;
    p.size = b.Size();
    p.X_OP = Pose::Identity();
    p.X_OP.translation() = 0.5 * (b.lo + b.hi);
    pieces.push_back(p);
  }
  return pieces;
}

}  // namespace

MadePart MakePartFromMesh(const TriangleMesh& mesh, const std::string& name,
                          const MakePartOptions& o) {
  BINPICK_THROW_UNLESS(!name.empty(), "part name is empty");
  BINPICK_THROW_UNLESS(o.scale > 0 && std::isfinite(o.scale),
                       "scale " << o.scale << " must be positive");
  BINPICK_THROW_UNLESS(o.density > 0, "density " << o.density << " must be positive");
  BINPICK_THROW_UNLESS(o.max_pieces >= 1, "max pieces " << o.max_pieces << " must be at least 1");
  mesh.Validate();
  MadePart made;
  PartModel& part = made.part;
  part.name = name;
  part.density = o.density;
  part.friction = o.friction;
  part.mesh = mesh;
  for (Vector3d& v : part.mesh.vertices) v *= o.scale;
  if (MeshVolume(part.mesh) < 0) {
    for (Eigen::Vector3i& f : part.mesh.faces) std::swap(f[1], f[2]);  // wound inward: turn out
  }
  made.moved_by = MeshCentroid(part.mesh);
  for (Vector3d& v : part.mesh.vertices) v -= made.moved_by;
  Rng rng(o.seed);
  made.symmetry = FindSymmetryAxis(part.mesh, 256, rng);
  const double largest = part.mesh.Bounds().Size().maxCoeff();
  made.voxel = o.voxel > 0 ? o.voxel : largest / 64;
  if (made.symmetry.Symmetric()) {
    part.symmetry_axis = made.symmetry.axis;
    Rng flip_rng(o.seed + 1);
    made.flip = MeasureHalfTurn(part.mesh, Vector3d::Zero(), Perpendicular(made.symmetry.axis), 256,
                                flip_rng);
    part.symmetry_flip = made.flip->Symmetric();
    part.pieces =
        RevolutionPieces(part.mesh, made.symmetry.axis, made.symmetry.radius, o.max_pieces);
    made.pieces_kind = "coaxial cylinders";
    made.voxel = (part.mesh.Bounds().Size().dot(made.symmetry.axis.cwiseAbs())) / 200;
  }
  if (part.pieces.empty()) {
    made.voxel = o.voxel > 0 ? o.voxel : largest / 64;
    part.pieces = BoxPieces(part.mesh, made.voxel, o.max_pieces);
    made.pieces_kind = "voxel boxes";
  }
  BINPICK_THROW_UNLESS(!part.pieces.empty(), "no voxel of " << made.voxel
                                                            << " m fits wholly inside the mesh of '"
                                                            << name << "': pass a smaller --voxel");
  return made;
}

}  // namespace binpick::core
