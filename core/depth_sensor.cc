#include "core/depth_sensor.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/ray_triangle.h"

namespace binpick::core {
namespace {

using Eigen::Vector3d;

// The depth t of the ray from the camera's origin along `dir` (dir.z = 1) through the triangle
// (a, a + e1, a + e2), or a negative value; edges inclusive by a hair, so neighbours leave no
// cracks.
double Intersect(const Vector3d& dir, const Vector3d& a, const Vector3d& e1, const Vector3d& e2) {
  return RayTriangle(Vector3d::Zero(), dir, a, e1, e2, 1e-9);
}

}  // namespace

void DepthSensorModel::Validate() const {
  camera.Validate();
  BINPICK_THROW_UNLESS(std::isfinite(depth_unit) && depth_unit > 0,
                       "sensor depth_unit " << depth_unit << " must be > 0");
  BINPICK_THROW_UNLESS(min_range > 0 && max_range > min_range &&
                           max_range / depth_unit < std::numeric_limits<uint16_t>::max(),
                       "sensor range [" << min_range << ", " << max_range
                                        << "] m is empty or does not fit 16-bit depth");
  BINPICK_THROW_UNLESS(std::isfinite(noise_coefficient) && noise_coefficient >= 0,
                       "sensor noise_coefficient " << noise_coefficient << " must be >= 0");
  BINPICK_THROW_UNLESS(
      grazing_start >= 0 && grazing_limit >= grazing_start && grazing_limit <= M_PI / 2,
      "sensor grazing angles " << grazing_start << ", " << grazing_limit
                               << " rad must satisfy 0 <= start <= limit <= pi/2");
}

double RayCastPixel(const PinholeCamera& camera, double u, double v, const TriangleMesh& mesh_C) {
  const Vector3d dir((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
  double best = -1;
  for (const Eigen::Vector3i& f : mesh_C.faces) {
    const Vector3d& a = mesh_C.vertices[f[0]];
    const double t = Intersect(dir, a, mesh_C.vertices[f[1]] - a, mesh_C.vertices[f[2]] - a);
    if (t > 0 && (best < 0 || t < best)) best = t;
  }
  return best;
}

DepthFrame RenderDepth(const DepthSensorModel& sensor, const Pose& X_WC,
                       std::span<const PlacedMesh> meshes, Rng* rng) {
  sensor.Validate();
  const PinholeCamera& k = sensor.camera;
  const std::size_t n_pixels = static_cast<std::size_t>(k.width) * k.height;
  std::vector<double> depth(n_pixels, std::numeric_limits<double>::infinity());
  std::vector<float> cos_incidence(n_pixels, 0.f);
  std::vector<int32_t> object(n_pixels, -1);
  const Pose X_CW = X_WC.inverse();

  for (const PlacedMesh& placed : meshes) {
    BINPICK_THROW_UNLESS(placed.mesh != nullptr, "RenderDepth: mesh " << placed.id << " is null");
    const Pose X_CM = X_CW * placed.X_WM;
    std::vector<Vector3d> v_C;
    v_C.reserve(placed.mesh->vertices.size());
    for (const Vector3d& v : placed.mesh->vertices) v_C.push_back(X_CM * v);
    for (const Eigen::Vector3i& f : placed.mesh->faces) {
      const Vector3d& a = v_C[f[0]];
      const Vector3d& b = v_C[f[1]];
      const Vector3d& c = v_C[f[2]];
      if (a.z() <= 1e-3 || b.z() <= 1e-3 || c.z() <= 1e-3) continue;
      const Vector3d e1 = b - a, e2 = c - a;
      const Vector3d normal = e1.cross(e2);
      const double normal_norm = normal.norm();
      if (normal_norm < 1e-18) continue;
      // the triangle's pixel footprint: its projected bounds, pixel centres at integers
      double u_lo = 1e300, u_hi = -1e300, v_lo = 1e300, v_hi = -1e300;
      for (const Vector3d* p : {&a, &b, &c}) {
        const double u = k.fx * p->x() / p->z() + k.cx;
        const double v = k.fy * p->y() / p->z() + k.cy;
        u_lo = std::min(u_lo, u), u_hi = std::max(u_hi, u);
        v_lo = std::min(v_lo, v), v_hi = std::max(v_hi, v);
      }
      const int u0 = std::max(0, static_cast<int>(std::ceil(u_lo - 1e-9)));
      const int u1 = std::min(k.width - 1, static_cast<int>(std::floor(u_hi + 1e-9)));
      const int v0 = std::max(0, static_cast<int>(std::ceil(v_lo - 1e-9)));
      const int v1 = std::min(k.height - 1, static_cast<int>(std::floor(v_hi + 1e-9)));
      for (int v = v0; v <= v1; ++v) {
        const double yn = (v - k.cy) / k.fy;
        for (int u = u0; u <= u1; ++u) {
          const Vector3d dir((u - k.cx) / k.fx, yn, 1.0);
          const double t = Intersect(dir, a, e1, e2);
          const std::size_t i = static_cast<std::size_t>(v) * k.width + u;
          if (t <= 0 || t >= depth[i]) continue;
          depth[i] = t;
          cos_incidence[i] =
              static_cast<float>(std::abs(normal.dot(dir)) / (normal_norm * dir.norm()));
          object[i] = placed.id;
        }
      }
    }
  }

  DepthFrame frame;
  frame.image.camera = k;
  frame.image.depth_unit = sensor.depth_unit;
  frame.image.X_WC = X_WC;
  frame.image.depth.assign(n_pixels, 0);
  const double cos_start = std::cos(sensor.grazing_start);
  const double cos_limit = std::cos(sensor.grazing_limit);
  for (std::size_t i = 0; i < n_pixels; ++i) {
    double z = depth[i];
    if (!std::isfinite(z)) continue;
    // draw both numbers for every hit pixel so that one pixel's fate never shifts the others'
    const double drop_draw = rng != nullptr ? UniformUnit(*rng) : 1.0;
    const double noise_draw = rng != nullptr ? StandardNormal(*rng) : 0.0;
    const double c = cos_incidence[i];
    bool keep = c > cos_limit;
    if (keep && c < cos_start && rng != nullptr) {
      // the chance of a return falls linearly in angle from grazing_start to grazing_limit
      const double angle = std::acos(std::clamp(c, 0.0, 1.0));
      const double p_return = (sensor.grazing_limit - angle) /
                              std::max(1e-12, sensor.grazing_limit - sensor.grazing_start);
      keep = drop_draw < p_return;
    }
    z += sensor.noise_coefficient * z * z * noise_draw;
    if (!keep || z < sensor.min_range || z > sensor.max_range) {
      object[i] = -1;
      continue;
    }
    frame.image.depth[i] = static_cast<uint16_t>(std::lround(z / sensor.depth_unit));
  }
  frame.object = std::move(object);
  return frame;
}

}  // namespace binpick::core
