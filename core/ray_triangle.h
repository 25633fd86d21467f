#pragma once
/// @file
/// The ray–triangle intersection that depth rendering, grasp planning and pose estimation share.

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace binpick::core {

/// Möller–Trumbore: the parameter t of the point o + t·d where the ray meets the triangle
/// (a, a + e1, a + e2), or −1 when it misses the triangle or runs parallel to its plane
/// (|det| < 1e-15). The ray meets the triangle where the hit's barycentric coordinates u, v are
/// ≥ −edge_tolerance and u + v ≤ 1 + edge_tolerance: depth rendering widens the edges by 1e-9 so
/// that neighbouring triangles leave no cracks. A t below 0 is a hit behind o.
inline double RayTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                          const Eigen::Vector3d& a, const Eigen::Vector3d& e1,
                          const Eigen::Vector3d& e2, double edge_tolerance = 0) {
  const Eigen::Vector3d pvec = d.cross(e2);
  const double det = e1.dot(pvec);
  if (std::abs(det) < 1e-15) return -1;
  const double inv = 1.0 / det;
  const Eigen::Vector3d tvec = o - a;
  const double u = tvec.dot(pvec) * inv;
  if (u < -edge_tolerance || u > 1 + edge_tolerance) return -1;
  const Eigen::Vector3d qvec = tvec.cross(e1);
  const double v = d.dot(qvec) * inv;
  if (v < -edge_tolerance || u + v > 1 + edge_tolerance) return -1;
  return e2.dot(qvec) * inv;
}

}  // namespace binpick::core
