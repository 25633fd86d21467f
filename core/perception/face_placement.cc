// The model's planar faces and cylindrical bands, and the poses that lay them onto a segment
// that is a plane or a piece of a cylinder (core/perception/pose_internal.h).
#include <algorithm>
#include <cmath>
#include <tuple>

#include <Eigen/Eigenvalues>

#include "core/perception/pose_internal.h"

namespace binpick::core::internal {

using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

// PlaceFaces: points are one plane when their RMS off it is at most kPlanar; a face they are
// longer than by more than kFit does not fit; a face longer than they by more than kSlide is
// also tried slid to either end; the least box is searched in steps of kBoxStep.
constexpr double kPlanar = 0.0015, kFit = 0.004, kSlide = 0.003;  // [m]
constexpr double kBoxStep = 2 * M_PI / 180;                       // [rad]
// Planes: at least kPlanePoints points each, with normals within kPlaneTurn of the plane's.
constexpr int kPlanePoints = 30;
constexpr double kPlaneTurn = 12 * M_PI / 180;
// PlaceBands: the normals all lie across one axis (their scatter's least eigenvalue at most
// kAcross) and spread around it (the middle one at least kSpread); a band fits when the points
// moved by its radius against their normals land within kBandFit RMS of one line.
constexpr double kAcross = 0.02, kSpread = 0.03, kBandFit = 0.002;  // kBandFit [m]
// faces and bands: coplanar within kCoplanarTurn and kCoplanarOffset; one radius within kSameRadius
constexpr double kCoplanarTurn = 0.02;    // [rad]
constexpr double kCoplanarOffset = 2e-4;  // [m]
constexpr double kSameRadius = 1e-4;      // [m]

}  // namespace

void PoseModel::FindFaces() {
  struct Group {
    Vector3d normal;
    double offset = 0, area = 0;
  };
  std::vector<Group> groups;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Vector3d& a = mesh.vertices[static_cast<size_t>(mesh.faces[f][0])];
    const Vector3d cr = (mesh.vertices[static_cast<size_t>(mesh.faces[f][1])] - a)
                            .cross(mesh.vertices[static_cast<size_t>(mesh.faces[f][2])] - a);
    if (cr.norm() < 1e-12) continue;
    const Vector3d n = cr.normalized();
    const double offset = n.dot(a);
    int g = 0;
    for (; g < static_cast<int>(groups.size()); ++g) {
      if (groups[static_cast<size_t>(g)].normal.dot(n) > std::cos(kCoplanarTurn) &&
          std::abs(groups[static_cast<size_t>(g)].offset - offset) < kCoplanarOffset)
        break;
    }
    if (g == static_cast<int>(groups.size())) groups.push_back({n, offset, 0});
    groups[static_cast<size_t>(g)].area += 0.5 * cr.norm();
  }
  for (const Group& g : groups) {
    if (g.area < kMinFaceArea) continue;
    // the samples on the face: their principal axes in its plane, and their extents
    std::vector<Vector3d> on;
    for (size_t k = 0; k < samples.size(); ++k) {
      const Vector3d p = samples[k].cast<double>();
      if (sample_normals[k].cast<double>().dot(g.normal) > std::cos(kCoplanarTurn) &&
          std::abs(g.normal.dot(p) - g.offset) < kCoplanarOffset)
        on.push_back(p);
    }
    if (on.size() < 10) continue;
    Vector3d mean = Vector3d::Zero();
    for (const Vector3d& p : on) mean += p;
    mean /= static_cast<double>(on.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Vector3d& p : on) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Face face;
    face.normal = g.normal;
    face.axis1 = eig.eigenvectors().col(2);
    face.axis1 = (face.axis1 - face.axis1.dot(g.normal) * g.normal).normalized();
    face.axis2 = g.normal.cross(face.axis1);
    double lo1 = 1e9, hi1 = -1e9, lo2 = 1e9, hi2 = -1e9;
    for (const Vector3d& p : on) {
      lo1 = std::min(lo1, face.axis1.dot(p)), hi1 = std::max(hi1, face.axis1.dot(p));
      lo2 = std::min(lo2, face.axis2.dot(p)), hi2 = std::max(hi2, face.axis2.dot(p));
    }
    face.extent1 = hi1 - lo1;
    face.extent2 = hi2 - lo2;
    face.centre =
        g.offset * g.normal + 0.5 * (lo1 + hi1) * face.axis1 + 0.5 * (lo2 + hi2) * face.axis2;
    faces.push_back(face);
  }
}

// The plane's normal is the direction of the 162-direction sphere with the most normals
// within kPlaneTurn, refined as their mean; its offset is their median.
std::vector<std::vector<Vector3f>> PoseModel::Planes(const std::vector<Vector3f>& points_C,
                                                     std::span<const Vector3f> normals,
                                                     int planes) const {
  std::vector<std::vector<Vector3f>> out;
  if (points_C.size() != normals.size() || faces.empty()) return out;
  const double cos_turn = std::cos(kPlaneTurn);
  std::vector<uint8_t> taken(points_C.size(), 0);
  static const std::vector<Vector3d> directions = TessellatedSphere(2);
  for (int plane = 0; plane < planes; ++plane) {
    auto normal_of = [&](size_t i) { return normals[i].cast<double>(); };
    size_t best_count = 0;
    Vector3d best_direction = Vector3d::Zero();
    for (const Vector3d& d : directions) {
      size_t count = 0;
      for (size_t i = 0; i < points_C.size(); ++i)
        count += !taken[i] && normal_of(i).allFinite() && normal_of(i).dot(d) >= cos_turn;
      if (count > best_count) best_count = count, best_direction = d;
    }
    if (best_count < static_cast<size_t>(kPlanePoints)) break;
    Vector3d n = Vector3d::Zero();
    std::vector<double> offsets;
    std::vector<size_t> along;  // the points with normals near n
    for (size_t i = 0; i < points_C.size(); ++i) {
      if (!taken[i] && normal_of(i).allFinite() && normal_of(i).dot(best_direction) >= cos_turn)
        n += normal_of(i);
    }
    n.normalize();
    for (size_t i = 0; i < points_C.size(); ++i) {
      if (!taken[i] && normal_of(i).allFinite() && normal_of(i).dot(n) >= cos_turn) {
        along.push_back(i);
        offsets.push_back(n.dot(points_C[i].cast<double>()));
      }
    }
    if (offsets.size() < static_cast<size_t>(kPlanePoints)) break;
    std::nth_element(offsets.begin(),
                     offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2),
                     offsets.end());
    const double offset = offsets[offsets.size() / 2];
    std::vector<Vector3f> in;
    for (const size_t i : along) {
      if (std::abs(n.dot(points_C[i].cast<double>()) - offset) > kPlanar) continue;
      in.push_back(points_C[i]);
      taken[i] = 1;
    }
    if (in.size() < static_cast<size_t>(kPlanePoints)) break;
    if (in.size() > 0.9 * static_cast<double>(points_C.size())) break;
    out.push_back(std::move(in));
  }
  return out;
}

// The face's normal onto the points' (turned to the camera), its major axis onto that of their
// least box either way, its centre onto the box's, or slid to either end of the face along each
// axis the points are shorter on. Faces the points do not fit on (longer, by more than kFit)
// give none.
std::vector<Pose> PoseModel::PlaceFaces(const std::vector<Vector3f>& points_C) const {
  std::vector<Pose> out;
  if (points_C.size() < 30 || faces.empty()) return out;
  Vector3d mean = Vector3d::Zero();
  for (const Vector3f& p : points_C) mean += p.cast<double>();
  mean /= static_cast<double>(points_C.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vector3f& p : points_C)
    cov += (p.cast<double>() - mean) * (p.cast<double>() - mean).transpose();
  cov /= static_cast<double>(points_C.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (std::sqrt(std::max(0.0, eig.eigenvalues()[0])) > kPlanar) return out;
  Vector3d normal = eig.eigenvectors().col(0);
  if (normal.dot(mean) > 0) normal = -normal;  // towards the camera
  const Vector3d major = eig.eigenvectors().col(2);
  // the points' box along `axis1` (in the plane): extents, and the centre in C
  const auto box_along = [&](const Vector3d& axis1) {
    const Vector3d axis2 = normal.cross(axis1);
    double lo1 = 1e9, hi1 = -1e9, lo2 = 1e9, hi2 = -1e9;
    for (const Vector3f& p : points_C) {
      const Vector3d q = p.cast<double>();
      lo1 = std::min(lo1, axis1.dot(q)), hi1 = std::max(hi1, axis1.dot(q));
      lo2 = std::min(lo2, axis2.dot(q)), hi2 = std::max(hi2, axis2.dot(q));
    }
    const Vector3d centre = mean + (0.5 * (lo1 + hi1) - axis1.dot(mean)) * axis1 +
                            (0.5 * (lo2 + hi2) - axis2.dot(mean)) * axis2;
    return std::tuple{hi1 - lo1, hi2 - lo2, centre};
  };
  // the in-plane axes: those of the points' least box (turned from the principal ones in steps
  // of kBoxStep; its larger extent first). A face partly hidden is a rectangle with a piece
  // cut off: its principal axes turn, its least box stays along its edges (on the bench's
  // fifty bracket piles, 2 more found and 5 fewer accepted wrong; docs/performance.md)
  Vector3d axis1 = major;
  {
    const Vector3d minor = normal.cross(major);
    double least = std::numeric_limits<double>::infinity();
    for (double angle = 0; angle < M_PI / 2; angle += kBoxStep) {
      const Vector3d a = std::cos(angle) * major + std::sin(angle) * minor;
      const auto [l1, l2, centre] = box_along(a);
      if (l1 * l2 < least) least = l1 * l2, axis1 = l1 >= l2 ? a : normal.cross(a);
    }
  }
  const auto [l1, l2, centre] = box_along(axis1);
  Eigen::Matrix3d B_seen;
  B_seen << axis1, normal.cross(axis1), normal;
  for (const Face& f : faces) {
    // the segment's major axis along the face's major axis, or (a squarish patch, or a face
    // seen mostly across) along its minor axis
    for (int across = 0; across < 2; ++across) {
      const Vector3d& fa = across ? f.axis2 : f.axis1;
      const double fl1 = across ? f.extent2 : f.extent1, fl2 = across ? f.extent1 : f.extent2;
      if (l1 > fl1 + kFit || l2 > fl2 + kFit) continue;
      const Vector3d fb = f.normal.cross(fa);
      for (const double sign : {1.0, -1.0}) {
        Eigen::Matrix3d B_face;
        B_face << sign * fa, sign * fb, f.normal;
        const Eigen::Matrix3d R = B_seen * B_face.transpose();
        std::vector<double> slides1 = {0}, slides2 = {0};
        if (fl1 - l1 > kSlide) slides1 = {0, 0.5 * (fl1 - l1), -0.5 * (fl1 - l1)};
        if (fl2 - l2 > kSlide) slides2 = {0, 0.5 * (fl2 - l2), -0.5 * (fl2 - l2)};
        for (const double s1 : slides1) {
          for (const double s2 : slides2) {
            // the face's point that lands on the segment's centre, in O
            const Vector3d at = f.centre + sign * (s1 * fa + s2 * fb);
            Pose X_CO = Pose::Identity();
            X_CO.linear() = R;
            X_CO.translation() = centre - R * at;
            out.push_back(X_CO);
          }
        }
      }
    }
  }
  return out;
}

// One band per radius (the built-in shaft has two: the shaft and the flange's rim).
void PoseModel::FindBands() {
  if (!config.symmetry.axis_O) return;
  const Vector3d a = config.symmetry.axis_O->normalized();
  const Vector3d& p0 = config.symmetry.point_O;
  for (const Eigen::Vector3i& f : mesh.faces) {
    double r_lo = 1e9, r_hi = 0, z_lo = 1e9, z_hi = -1e9;
    for (int k = 0; k < 3; ++k) {
      const Vector3d d = mesh.vertices[static_cast<size_t>(f[k])] - p0;
      const double z = d.dot(a), r = (d - z * a).norm();
      r_lo = std::min(r_lo, r), r_hi = std::max(r_hi, r);
      z_lo = std::min(z_lo, z), z_hi = std::max(z_hi, z);
    }
    if (r_hi - r_lo > kSameRadius || z_hi - z_lo < 1e-4 || r_lo < 1e-3) continue;
    const double r = 0.5 * (r_lo + r_hi);
    auto band = std::find_if(bands.begin(), bands.end(),
                             [&](const Band& b) { return std::abs(b.radius - r) < kSameRadius; });
    if (band == bands.end()) {
      bands.push_back({r, z_lo, z_hi});
    } else {
      band->z_lo = std::min(band->z_lo, z_lo), band->z_hi = std::max(band->z_hi, z_hi);
    }
  }
  std::erase_if(
      bands, [](const Band& b) { return 2 * M_PI * b.radius * (b.z_hi - b.z_lo) < kMinFaceArea; });
}

// For each band whose radius fits, the part's axis along the points' line either way, slid so
// that the points' span lies within the band: at either end and in the middle. The roll about
// the axis does not matter.
std::vector<Pose> PoseModel::PlaceBands(const std::vector<Vector3f>& points_C,
                                        std::span<const Vector3f> normals_C) const {
  std::vector<Pose> out;
  if (bands.empty() || points_C.size() < 30 || normals_C.size() != points_C.size()) return out;
  const auto normal = [&](size_t i) { return normals_C[i].cast<double>().normalized(); };
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < points_C.size(); ++i) scatter += normal(i) * normal(i).transpose();
  scatter /= static_cast<double>(points_C.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  if (eig.eigenvalues()[0] > kAcross || eig.eigenvalues()[1] < kSpread) return out;
  const Vector3d axis = eig.eigenvectors().col(0);
  const Vector3d a_O = config.symmetry.axis_O->normalized();
  for (const Band& band : bands) {
    // the points moved onto the axis; their mean, and their scatter across the axis
    std::vector<Vector3d> on_axis(points_C.size());
    Vector3d c = Vector3d::Zero();
    for (size_t i = 0; i < points_C.size(); ++i) {
      on_axis[i] = points_C[i].cast<double>() - band.radius * normal(i);
      c += on_axis[i];
    }
    c /= static_cast<double>(points_C.size());
    double off = 0, t_lo = 1e9, t_hi = -1e9;
    for (size_t i = 0; i < points_C.size(); ++i) {
      const Vector3d d = on_axis[i] - c;
      off += (d - d.dot(axis) * axis).squaredNorm();
      const double t = (points_C[i].cast<double>() - c).dot(axis);
      t_lo = std::min(t_lo, t), t_hi = std::max(t_hi, t);
    }
    if (std::sqrt(off / static_cast<double>(points_C.size())) > kBandFit) continue;
    for (const double sign : {1.0, -1.0}) {
      // the point of O's axis at z (from point_O) lands at c + axis (tau + sign z); the points'
      // span [t_lo, t_hi] lies within the band for tau in [lo, hi]
      const double lo = sign > 0 ? t_hi - band.z_hi : band.z_lo + t_hi;
      const double hi = sign > 0 ? t_lo - band.z_lo : band.z_hi + t_lo;
      if (hi < lo - kFit) continue;  // longer than the band
      std::vector<double> taus = {0.5 * (lo + hi)};
      if (hi - lo > 2 * kSlide) taus = {lo, 0.5 * (lo + hi), hi};
      Pose X_CO = Pose::Identity();
      X_CO.linear() = Eigen::Quaterniond::FromTwoVectors(a_O, sign * axis).toRotationMatrix();
      for (const double tau : taus) {
        X_CO.translation() = c + tau * axis - X_CO.linear() * config.symmetry.point_O;
        out.push_back(X_CO);
      }
    }
  }
  return out;
}

}  // namespace binpick::core::internal
