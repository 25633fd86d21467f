// How a pose of the part accounts for the depth frame: the model rasterised into the frame's
// pixels, each explained, seen through or neutral (core/perception/pose_internal.h).
#include <algorithm>
#include <cmath>

#include "core/depth_sensor.h"
#include "core/perception/pose_internal.h"

namespace binpick::core::internal {

using Eigen::Vector3d;
using Eigen::Vector3f;

double Violations(const TriangleMesh& mesh, const PoseEstimationConfig& cfg,
                  const DepthImage& image, const Pose& X_WO, std::span<const Vector3f> seen_W) {
  const PinholeCamera& cam = image.camera;
  const Eigen::Isometry3d X_CW_d = image.X_WC.inverse();
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const Vector3f& p : seen_W) {
    const Vector3d q = X_CW_d * p.cast<double>();
    const double u = cam.fx * q.x() / q.z() + cam.cx, v = cam.fy * q.y() / q.z() + cam.cy;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
    v0 = std::min(v0, v);
    v1 = std::max(v1, v);
  }
  const int margin = 25;  // px: room for parts of the model the segment does not show
  const int iu0 = std::clamp(static_cast<int>(std::floor(u0)) - margin, 0, cam.width - 1);
  const int iv0 = std::clamp(static_cast<int>(std::floor(v0)) - margin, 0, cam.height - 1);
  const int iu1 = std::clamp(static_cast<int>(std::ceil(u1)) + margin, 0, cam.width - 1);
  const int iv1 = std::clamp(static_cast<int>(std::ceil(v1)) + margin, 0, cam.height - 1);
  DepthSensorModel roi;
  roi.camera = cam;
  roi.camera.width = iu1 - iu0 + 1;
  roi.camera.height = iv1 - iv0 + 1;
  roi.camera.cx = cam.cx - iu0;
  roi.camera.cy = cam.cy - iv0;
  roi.depth_unit = image.depth_unit;
  const PlacedMesh placed{&mesh, X_WO, 0};
  const DepthFrame model = RenderDepth(roi, image.X_WC, {&placed, 1}, nullptr);
  int seen = 0, through = 0;
  for (int v = 0; v < roi.camera.height; ++v) {
    for (int u = 0; u < roi.camera.width; ++u) {
      const uint16_t zm = model.image.depth[static_cast<size_t>(v * roi.camera.width + u)];
      if (zm == 0) continue;
      ++seen;
      const uint16_t zo = image.depth[static_cast<size_t>((v + iv0) * cam.width + u + iu0)];
      if (zo != 0 && (zo - zm) * image.depth_unit > cfg.see_through) ++through;
    }
  }
  return seen > 0 ? through / static_cast<double>(seen) : 1.0;
}

namespace {

// The model's depth over the pixels [iu0, iu0 + rw) × [iv0, iv0 + rh) of `cam`, seen from C at
// X_CO: its front faces rasterised (closed mesh, outward normals), pixel centres at integer
// coordinates as RenderDepth has them, without the faces the sensor sees beyond its grazing
// limit. Into `ibuf` (rw × rh, zeroed): per pixel the inverse depth of the nearest front face
// (0: none), negative where that face is beyond the sensor's grazing limit (it returns nothing
// and hides what is behind it).
void RasteriseInverseDepth(const TriangleMesh& mesh, const Pose& X_CO, const PinholeCamera& cam,
                           int iu0, int iv0, int rw, int rh, std::vector<float>& ibuf) {
  const DepthSensorModel sensor;
  const double cos_limit = std::cos(sensor.grazing_limit);
  // the vertices in C, and projected: pixel coordinates in the region, inverse depth
  struct Projected {
    Vector3d p_C;
    double u, v, iz;
  };
  thread_local std::vector<Projected> vertex;
  vertex.resize(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    Projected& q = vertex[i];
    q.p_C = X_CO * mesh.vertices[i];
    q.iz = q.p_C.z() > 1e-3 ? 1.0 / q.p_C.z() : 0.0;  // 0: at or behind the camera
    q.u = cam.fx * q.p_C.x() * q.iz + cam.cx - iu0;
    q.v = cam.fy * q.p_C.y() * q.iz + cam.cy - iv0;
  }
  // whether the sensor sees a face of `normal` along the ray `dir` (within its grazing limit)
  auto within_limit = [&](const Vector3d& normal, const Vector3d& dir) {
    const double nd = normal.dot(dir);
    return nd * nd >= cos_limit * cos_limit * normal.squaredNorm() * dir.squaredNorm();
  };
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Projected* q[3] = {&vertex[static_cast<size_t>(f[0])], &vertex[static_cast<size_t>(f[1])],
                             &vertex[static_cast<size_t>(f[2])]};
    if (q[0]->iz == 0 || q[1]->iz == 0 || q[2]->iz == 0) continue;
    double pu[3], pv[3], iz[3];
    for (int i = 0; i < 3; ++i) pu[i] = q[i]->u, pv[i] = q[i]->v, iz[i] = q[i]->iz;
    // The projected area's sign is the sign of normal · a over the three depths (the triple
    // product of the vertices): positive for a back face
    const double area = (pu[1] - pu[0]) * (pv[2] - pv[0]) - (pu[2] - pu[0]) * (pv[1] - pv[0]);
    if (area >= -1e-12) continue;  // a back face, or edge on
    const double inv_area = 1.0 / area;
    const Vector3d& a = q[0]->p_C;
    const Vector3d normal = (q[1]->p_C - a).cross(q[2]->p_C - a);
    // The rays the sensor sees the face along form a convex cone: when the rays to all three
    // vertices are in it, so is every ray through the face
    const bool all_within = within_limit(normal, a) && within_limit(normal, q[1]->p_C) &&
                            within_limit(normal, q[2]->p_C);
    const int fu0 = std::max(0, static_cast<int>(std::ceil(std::min({pu[0], pu[1], pu[2]}))));
    const int fu1 = std::min(rw - 1, static_cast<int>(std::floor(std::max({pu[0], pu[1], pu[2]}))));
    const int fv0 = std::max(0, static_cast<int>(std::ceil(std::min({pv[0], pv[1], pv[2]}))));
    const int fv1 = std::min(rh - 1, static_cast<int>(std::floor(std::max({pv[0], pv[1], pv[2]}))));
    // Each weight is linear in u and v (w_e = (c_e(v) + k_e u) / area, c_e(v) = c_e0 + dc_e v),
    // so its sign bounds a row's u on one side, at an intercept linear in v; the exact test
    // below stays for the span's ends
    const double k[3] = {pv[1] - pv[2], pv[2] - pv[0], pv[0] - pv[1]};
    const double c0[3] = {pu[1] * pv[2] - pu[2] * pv[1], pu[2] * pv[0] - pu[0] * pv[2],
                          area - (pu[1] * pv[2] - pu[2] * pv[1]) - (pu[2] * pv[0] - pu[0] * pv[2])};
    const double dc[3] = {pu[2] - pu[1], pu[0] - pu[2], pu[1] - pu[0]};
    // per edge: 0 none (constant sign), 1 a lower bound, 2 an upper bound on u; intercept a + b v
    int kind[3];
    double u_at0[3], u_per_v[3], slack[3];
    for (int edge = 0; edge < 3; ++edge) {
      const double slope = k[edge] * inv_area;
      kind[edge] = std::abs(slope) < 1e-12 ? 0 : slope > 0 ? 1 : 2;
      u_at0[edge] = kind[edge] == 0 ? 0 : -c0[edge] / k[edge];
      u_per_v[edge] = kind[edge] == 0 ? 0 : -dc[edge] / k[edge];
      slack[edge] = kind[edge] == 0 ? 0 : 1e-9 / std::abs(slope) + 1e-6;
    }
    for (int v = fv0; v <= fv1; ++v) {
      double lo = fu0, hi = fu1;
      bool empty = false;
      for (int edge = 0; edge < 3; ++edge) {
        // (c_e + k_e u) / area >= -1e-9, as the test below, and a margin for rounding
        if (kind[edge] == 0) {
          if ((c0[edge] + dc[edge] * v) * inv_area < -1e-9) empty = true;
        } else if (kind[edge] == 1) {
          lo = std::max(lo, u_at0[edge] + u_per_v[edge] * v - slack[edge]);
        } else {
          hi = std::min(hi, u_at0[edge] + u_per_v[edge] * v + slack[edge]);
        }
      }
      const double c0v = c0[0] + dc[0] * v, c1v = c0[1] + dc[1] * v, k0 = k[0], k1 = k[1];
      if (empty || lo > hi) continue;
      const int su0 = std::max(fu0, static_cast<int>(std::ceil(lo)));
      const int su1 = std::min(fu1, static_cast<int>(std::floor(hi)));
      // the barycentric weights of the pixel centres, and the inverse depth, are linear along
      // the row
      const double dw0 = k0 * inv_area, dw1 = k1 * inv_area;
      double w0 = (c0v + k0 * su0) * inv_area, w1 = (c1v + k1 * su0) * inv_area;
      for (int u = su0; u <= su1; ++u, w0 += dw0, w1 += dw1) {
        const double w2 = 1 - w0 - w1;
        if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
        const auto inverse =
            static_cast<float>(iz[2] + w0 * (iz[0] - iz[2]) + w1 * (iz[1] - iz[2]));
        float& ib = ibuf[static_cast<size_t>(v * rw + u)];
        if (inverse <= std::abs(ib)) continue;  // behind the nearest face so far
        ib = all_within || within_limit(normal, Vector3d((u + iu0 - cam.cx) / cam.fx,
                                                         (v + iv0 - cam.cy) / cam.fy, 1.0))
                 ? inverse
                 : -inverse;
      }
    }
  }
}

}  // namespace

Explanation Explain(const TriangleMesh& mesh, const Box& bounds_O, const PoseEstimationConfig& cfg,
                    const DepthImage& image, const Pose& X_WO, double tolerance_scale,
                    bool collect) {
  Explanation e;
  const PinholeCamera& cam = image.camera;
  const Pose X_CO = image.X_WC.inverse() * X_WO;
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int c = 0; c < 8; ++c) {
    const Vector3d corner((c & 1) ? bounds_O.hi.x() : bounds_O.lo.x(),
                          (c & 2) ? bounds_O.hi.y() : bounds_O.lo.y(),
                          (c & 4) ? bounds_O.hi.z() : bounds_O.lo.z());
    const Vector3d q = X_CO * corner;
    if (q.z() < 0.05) return e;  // behind or at the camera: nothing sensible to explain
    const double u = cam.fx * q.x() / q.z() + cam.cx, v = cam.fy * q.y() / q.z() + cam.cy;
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  const int iu0 = std::clamp(static_cast<int>(std::floor(u0)) - 1, 0, cam.width - 1);
  const int iv0 = std::clamp(static_cast<int>(std::floor(v0)) - 1, 0, cam.height - 1);
  const int iu1 = std::clamp(static_cast<int>(std::ceil(u1)) + 1, 0, cam.width - 1);
  const int iv1 = std::clamp(static_cast<int>(std::ceil(v1)) + 1, 0, cam.height - 1);
  if (iu1 <= iu0 || iv1 <= iv0) return e;
  // the model's depth over the pixels [iu0, iu1] × [iv0, iv1]
  const int rw = iu1 - iu0 + 1, rh = iv1 - iv0 + 1;
  thread_local std::vector<float> ibuf;
  ibuf.assign(static_cast<size_t>(rw * rh), 0.0f);
  RasteriseInverseDepth(mesh, X_CO, cam, iu0, iv0, rw, rh, ibuf);
  const Eigen::Matrix3f R = image.X_WC.linear().cast<float>();
  const Vector3f t = image.X_WC.translation().cast<float>();
  for (int v = 0; v < rh; ++v) {
    for (int u = 0; u < rw; ++u) {
      const float ib = ibuf[static_cast<size_t>(v * rw + u)];
      if (ib <= 0) continue;  // no face, or the nearest beyond the grazing limit
      const double zb = 1.0 / ib;
      // quantised as the sensor's depth
      const double zm = std::floor(zb / image.depth_unit + 0.5) * image.depth_unit;
      ++e.footprint;
      const int pixel = (v + iv0) * cam.width + u + iu0;
      const uint16_t zo = image.depth[static_cast<size_t>(pixel)];
      if (zo == 0) continue;
      const double z = zo * image.depth_unit;
      const double dz = z - zm;
      if (dz > tolerance_scale * cfg.see_through) {
        ++e.through;
      } else if (std::abs(dz) <= tolerance_scale * cfg.explain_tolerance) {
        const double r = dz / (tolerance_scale * cfg.explain_tolerance);
        e.soft += 1 - r * r;
        if (!collect) {
          e.pixels.push_back(pixel);  // counted only: Score needs the number
          continue;
        }
        const Vector3f p_C(static_cast<float>((u + iu0 - cam.cx) / cam.fx * z),
                           static_cast<float>((v + iv0 - cam.cy) / cam.fy * z),
                           static_cast<float>(z));
        e.pixels.push_back(pixel);
        e.points_W.push_back(R * p_C + t);
      }
    }
  }
  return e;
}

}  // namespace binpick::core::internal
