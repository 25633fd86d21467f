#include "core/grasp_planner.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/ray_triangle.h"
#include "core/swept_volume.h"

namespace binpick::core {
namespace {

using Eigen::Vector3d;

Vector3d FaceNormal(const TriangleMesh& mesh, int f) {
  const Eigen::Vector3i& i = mesh.faces[f];
  return (mesh.vertices[i[1]] - mesh.vertices[i[0]])
      .cross(mesh.vertices[i[2]] - mesh.vertices[i[0]])
      .normalized();
}

// Area-weighted surface sampling.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(const TriangleMesh& mesh) : mesh_(mesh) {
    double total = 0;
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      const Eigen::Vector3i& i = mesh.faces[f];
      total += 0.5 * (mesh.vertices[i[1]] - mesh.vertices[i[0]])
                         .cross(mesh.vertices[i[2]] - mesh.vertices[i[0]])
                         .norm();
      cumulative_.push_back(total);
    }
    BINPICK_THROW_UNLESS(total > 0, "part mesh has no area");
  }
  double area() const { return cumulative_.back(); }
  // a point and the index of its face
  std::pair<Vector3d, int> Sample(Rng& rng) const {
    const double pick = UniformUnit(rng) * area();
    const int f = static_cast<int>(std::min<size_t>(
        std::upper_bound(cumulative_.begin(), cumulative_.end(), pick) - cumulative_.begin(),
        cumulative_.size() - 1));
    const double r1 = std::sqrt(UniformUnit(rng)), r2 = UniformUnit(rng);
    const Eigen::Vector3i& i = mesh_.faces[f];
    const Vector3d p = (1 - r1) * mesh_.vertices[i[0]] + r1 * (1 - r2) * mesh_.vertices[i[1]] +
                       r1 * r2 * mesh_.vertices[i[2]];
    return {p, f};
  }

 private:
  const TriangleMesh& mesh_;
  std::vector<double> cumulative_;
};

// The area [m²] of the part's surface pressed by the finger whose inner face is the plane
// y = side·width/2 in G: samples within 0.3 mm of it, facing it, inside the finger's face.
double PatchArea(const std::vector<Vector3d>& samples_G, const std::vector<Vector3d>& normals_G,
                 double area_per_sample, const GripperModel& gripper, double width, int side) {
  int count = 0;
  for (size_t k = 0; k < samples_G.size(); ++k) {
    const Vector3d& p = samples_G[k];
    if (std::abs(p.y() - side * width / 2) > 3e-4) continue;
    if (normals_G[k].y() * side < 0.95) continue;
    if (std::abs(p.x()) > gripper.finger_width / 2) continue;
    if (p.z() < gripper.finger_base_z || p.z() > gripper.tip_z()) continue;
    ++count;
  }
  return count * area_per_sample;
}

}  // namespace

void GraspPlannerConfig::Validate() const {
  BINPICK_THROW_UNLESS(target_count > 0, "planner target_count " << target_count << " must be > 0");
  BINPICK_THROW_UNLESS(max_contact_samples > 0,
                       "planner max_contact_samples " << max_contact_samples << " must be > 0");
  BINPICK_THROW_UNLESS(approach_angles > 0,
                       "planner approach_angles " << approach_angles << " must be > 0");
  BINPICK_THROW_UNLESS(max_normal_angle > 0 && max_normal_angle < std::numbers::pi / 2,
                       "planner max_normal_angle " << max_normal_angle << " must be in (0, pi/2)");
  BINPICK_THROW_UNLESS(min_width > 0 && clearance >= 0, "planner min_width "
                                                            << min_width << " and clearance "
                                                            << clearance << " must be positive");
  BINPICK_THROW_UNLESS(min_contact_depth > 0 && max_contact_depth >= min_contact_depth,
                       "planner contact depth range [" << min_contact_depth << ", "
                                                       << max_contact_depth << "] is empty");
  BINPICK_THROW_UNLESS(grip_force > 0 && gravity > 0 && pad_radius > 0,
                       "planner grip_force, gravity and pad_radius must be > 0");
  BINPICK_THROW_UNLESS(gravity_cone >= 0 && gravity_cone <= std::numbers::pi,
                       "planner gravity_cone " << gravity_cone << " must be in [0, pi]");
}

bool TriangleIntersectsBox(const Vector3d& a, const Vector3d& b, const Vector3d& c,
                           const Box& box) {
  const Vector3d centre = (box.lo + box.hi) / 2;
  const Vector3d half = (box.hi - box.lo) / 2;
  const Vector3d v0 = a - centre, v1 = b - centre, v2 = c - centre;
  // the box's own axes
  for (int k = 0; k < 3; ++k) {
    const double lo = std::min({v0[k], v1[k], v2[k]});
    const double hi = std::max({v0[k], v1[k], v2[k]});
    if (lo > half[k] || hi < -half[k]) return false;
  }
  const Vector3d e[3] = {v1 - v0, v2 - v1, v0 - v2};
  // the triangle's plane
  const Vector3d n = e[0].cross(e[1]);
  {
    const double r = half.dot(n.cwiseAbs());
    const double s = n.dot(v0);
    if (std::abs(s) > r) return false;
  }
  // the nine edge × axis directions
  for (const Vector3d& edge : e) {
    for (int k = 0; k < 3; ++k) {
      const Vector3d axis = Vector3d::Unit(k).cross(edge);
      if (axis.squaredNorm() < 1e-24) continue;
      const double p0 = axis.dot(v0), p1 = axis.dot(v1), p2 = axis.dot(v2);
      const double r = half.dot(axis.cwiseAbs());
      if (std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r) return false;
    }
  }
  return true;
}

std::vector<Box> GripperBoxes(const GripperModel& gripper, double opening) {
  const double w = gripper.finger_width / 2, t = gripper.finger_thickness;
  const double zb = gripper.finger_base_z, zt = gripper.tip_z();
  std::vector<Box> boxes;
  boxes.push_back({{-w, opening / 2, zb}, {w, opening / 2 + t, zt}});
  boxes.push_back({{-w, -opening / 2 - t, zb}, {w, -opening / 2, zt}});
  const double y = gripper.preshape_opening / 2 + t;
  boxes.push_back(
      {{-gripper.palm_width / 2, -y, zb - gripper.palm_depth}, {gripper.palm_width / 2, y, zb}});
  return boxes;
}

bool GripperCollidesWithMesh(const GripperModel& gripper, const Pose& X_OG, double grasp_opening,
                             const TriangleMesh& mesh_O, double contact_tolerance) {
  const SweptVolume volume(gripper, gripper.preshape_opening, grasp_opening);
  std::vector<Box> boxes;
  for (Finger f : {Finger::kPlusY, Finger::kMinusY}) {
    boxes.push_back(volume.approach_box(f));
    Box closing = volume.closing_box(f);
    // the inner faces touch the part at the grasp: leave them a hair of room
    if (f == Finger::kPlusY) {
      closing.lo.y() += contact_tolerance;
    } else {
      closing.hi.y() -= contact_tolerance;
    }
    boxes.push_back(closing);
  }
  Box palm = GripperBoxes(gripper, gripper.preshape_opening)[2];
  palm.lo.z() -= gripper.approach_distance;  // the palm's approach sweep
  boxes.push_back(palm);

  Box bounds{Vector3d::Constant(1e300), Vector3d::Constant(-1e300)};
  for (const Box& b : boxes) bounds = {bounds.lo.cwiseMin(b.lo), bounds.hi.cwiseMax(b.hi)};
  const Pose X_GO = X_OG.inverse();
  std::vector<Vector3d> v_G;
  v_G.reserve(mesh_O.vertices.size());
  for (const Vector3d& v : mesh_O.vertices) v_G.push_back(X_GO * v);
  for (const Eigen::Vector3i& f : mesh_O.faces) {
    const Vector3d& a = v_G[f[0]];
    const Vector3d& b = v_G[f[1]];
    const Vector3d& c = v_G[f[2]];
    const Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    if ((lo.array() > bounds.hi.array()).any() || (hi.array() < bounds.lo.array()).any()) continue;
    for (const Box& box : boxes) {
      if (TriangleIntersectsBox(a, b, c, box)) return true;
    }
  }
  return false;
}

double GravitySafetyFactor(const Vector3d& com_G, double contact_z, double width, double mass,
                           double friction, double patch_radius, const GraspPlannerConfig& config) {
  BINPICK_THROW_UNLESS(width > 0 && mass > 0 && friction > 0 && patch_radius > 0,
                       "GravitySafetyFactor: width " << width << ", mass " << mass << ", friction "
                                                     << friction << " and patch radius "
                                                     << patch_radius << " must be > 0");
  const Vector3d r = com_G - Vector3d(0, 0, contact_z);
  const double weight = mass * config.gravity;
  // gravity directions: +z_G and a Fibonacci spiral over the cap of half-angle gravity_cone
  constexpr int kDirections = 96;
  const double cos_cone = std::cos(config.gravity_cone);
  double least = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kDirections; ++k) {
    const double cz = 1 - (1 - cos_cone) * k / (kDirections - 1);
    const double s = std::sqrt(std::max(0.0, 1 - cz * cz));
    const double phi = k * std::numbers::pi * (3 - std::sqrt(5.0));
    const Vector3d u(s * std::cos(phi), s * std::sin(phi), cz);
    const Vector3d f = weight * u;
    const Vector3d tau = r.cross(f);
    const double normal = config.grip_force - std::abs(f.y()) / 2;
    if (normal <= 0) return 0;
    const Vector3d f_t(f.x(), 0, f.z());
    const Vector3d tau_p(tau.x(), 0, tau.z());
    // per finger: half the tangential load, the couple that carries τ⊥, half the torsion,
    // against the Coulomb limit μN and the soft-finger torsion limit μρN (linear interaction)
    const double demand = (f_t.norm() / 2 + tau_p.norm() / width) / (friction * normal) +
                          (std::abs(tau.y()) / 2) / (friction * patch_radius * normal);
    least = std::min(least, demand > 0 ? 1 / demand : std::numeric_limits<double>::infinity());
  }
  return least;
}

std::vector<PlannedGrasp> PlanGrasps(const PartModel& part, const GripperModel& gripper,
                                     const GraspPlannerConfig& config, Rng& rng) {
  part.Validate();
  gripper.Validate();
  config.Validate();
  const TriangleMesh& mesh = part.mesh;
  BINPICK_THROW_UNLESS(!mesh.faces.empty(), "part '" << part.name << "' has no mesh to plan on");
  const SurfaceSampler sampler(mesh);
  // dense surface samples for contact patches: about one per 0.25 mm²
  const int n_dense = std::clamp(static_cast<int>(sampler.area() / 0.25e-6), 1000, 200000);
  std::vector<Vector3d> dense_O, dense_n_O;
  for (int k = 0; k < n_dense; ++k) {
    const auto [p, f] = sampler.Sample(rng);
    dense_O.push_back(p);
    dense_n_O.push_back(FaceNormal(mesh, f));
  }
  const double area_per_sample = sampler.area() / n_dense;
  const Vector3d com_O = part.CenterOfMass();
  const double mass = part.Mass();
  const double max_width = gripper.preshape_opening - config.clearance;
  const double max_depth = std::min(config.max_contact_depth, gripper.finger_length - 0.002);

  std::vector<PlannedGrasp> out;
  for (int sample = 0;
       sample < config.max_contact_samples && static_cast<int>(out.size()) < config.target_count;
       ++sample) {
    const auto [p1, f1] = sampler.Sample(rng);
    const Vector3d n1 = FaceNormal(mesh, f1);
    // the opposite contact: the first surface behind p1 along −n1
    double t_best = -1;
    int f2 = -1;
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      if (static_cast<int>(f) == f1) continue;
      const Eigen::Vector3i& i = mesh.faces[f];
      const double t =
          RayTriangle(p1, -n1, mesh.vertices[i[0]], mesh.vertices[i[1]] - mesh.vertices[i[0]],
                      mesh.vertices[i[2]] - mesh.vertices[i[0]]);
      if (t > 1e-7 && (t_best < 0 || t < t_best)) t_best = t, f2 = static_cast<int>(f);
    }
    const double phase = UniformUnit(rng) * 2 * std::numbers::pi / config.approach_angles;
    if (f2 < 0 || t_best < config.min_width || t_best > max_width) continue;
    const Vector3d n2 = FaceNormal(mesh, f2);
    if (std::acos(std::clamp(-n2.dot(n1), -1.0, 1.0)) > config.max_normal_angle) continue;
    const Vector3d p2 = p1 - t_best * n1;
    const Vector3d centre = (p1 + p2) / 2;
    const Vector3d& y = n1;  // the +y finger presses on p1
    const Vector3d a = y.unitOrthogonal();
    const Vector3d b = y.cross(a);
    for (int k = 0; k < config.approach_angles; ++k) {
      const double angle = phase + 2 * std::numbers::pi * k / config.approach_angles;
      const Vector3d z = std::cos(angle) * a + std::sin(angle) * b;
      const Vector3d x = y.cross(z);
      const double depth = UniformReal(rng, config.min_contact_depth, max_depth);
      const double contact_z = gripper.tip_z() - depth;
      Pose X_OG = Pose::Identity();
      X_OG.linear().col(0) = x;
      X_OG.linear().col(1) = y;
      X_OG.linear().col(2) = z;
      X_OG.translation() = centre - contact_z * z;
      bool distinct = true;
      for (const PlannedGrasp& g : out) {
        const double dp = (g.record.X_OG.translation() - X_OG.translation()).norm();
        const double dr =
            Eigen::AngleAxisd(g.record.X_OG.linear().transpose() * X_OG.linear()).angle();
        if (dp < config.min_separation && dr < config.min_rotation) {
          distinct = false;
          break;
        }
      }
      if (!distinct) continue;
      if (GripperCollidesWithMesh(gripper, X_OG, t_best, mesh)) continue;

      const Pose X_GO = X_OG.inverse();
      std::vector<Vector3d> dense_G(dense_O.size()), dense_n_G(dense_O.size());
      for (size_t s = 0; s < dense_O.size(); ++s) {
        dense_G[s] = X_GO * dense_O[s];
        dense_n_G[s] = X_GO.linear() * dense_n_O[s];
      }
      const double area =
          std::min(PatchArea(dense_G, dense_n_G, area_per_sample, gripper, t_best, +1),
                   PatchArea(dense_G, dense_n_G, area_per_sample, gripper, t_best, -1));
      const double rho =
          std::max(config.pad_radius, 2.0 / 3.0 * std::sqrt(area / std::numbers::pi));
      PlannedGrasp g;
      g.width = t_best;
      g.contact_plus_O = p1;
      g.contact_minus_O = p2;
      g.patch_radius = rho;
      g.record.X_OG = X_OG;
      const double half =
          std::clamp((t_best / 2 - gripper.closed_half_opening) / gripper.link_length, 0.0, 1.0);
      const double theta = std::asin(half);
      g.record.finger_joint_angles = {theta, theta};
      g.record.stability =
          GravitySafetyFactor(X_GO * com_O, contact_z, t_best, mass, part.friction, rho, config);
      out.push_back(std::move(g));
      if (static_cast<int>(out.size()) >= config.target_count) break;
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const PlannedGrasp& l, const PlannedGrasp& r) {
    return l.record.stability > r.record.stability;
  });
  return out;
}

}  // namespace binpick::core
