#include "core/geometry.h"

#include <cmath>

#include "core/error.h"

namespace binpick::core {

std::array<Eigen::Vector3d, 8> Box::Corners() const {
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    corners[i] = Eigen::Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                                 (i & 4) ? hi.z() : lo.z());
  }
  return corners;
}

Box TransformedBounds(const Pose& X_AB, const Box& box_B) {
  // the bounds of the moved box are those of its moved corners
  Box out{Eigen::Vector3d::Constant(INFINITY), Eigen::Vector3d::Constant(-INFINITY)};
  for (const Eigen::Vector3d& c : box_B.Corners()) {
    const Eigen::Vector3d p = X_AB * c;
    out.lo = out.lo.cwiseMin(p);
    out.hi = out.hi.cwiseMax(p);
  }
  return out;
}

Pose PoseFromPositionQuaternion(const Eigen::Vector3d& position, const Eigen::Quaterniond& q) {
  BINPICK_THROW_UNLESS(position.allFinite(),
                       "pose position is not finite: " << position.transpose());
  BINPICK_THROW_UNLESS(q.coeffs().allFinite() && q.norm() > 1e-9,
                       "pose quaternion (w x y z) = (" << q.w() << " " << q.x() << " " << q.y()
                                                       << " " << q.z() << ") is not a rotation");
  Pose X = Pose::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = position;
  return X;
}

Box TriangleMesh::Bounds() const {
  BINPICK_THROW_UNLESS(!vertices.empty(), "mesh has no vertices");
  Box b{vertices[0], vertices[0]};
  for (const Eigen::Vector3d& v : vertices) {
    b.lo = b.lo.cwiseMin(v);
    b.hi = b.hi.cwiseMax(v);
  }
  return b;
}

void TriangleMesh::Validate() const {
  BINPICK_THROW_UNLESS(!vertices.empty() && !faces.empty(), "mesh is empty ("
                                                                << vertices.size() << " vertices, "
                                                                << faces.size() << " faces)");
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    BINPICK_THROW_UNLESS(vertices[i].allFinite(), "mesh vertex " << i << " is not finite");
  }
  const int n = static_cast<int>(vertices.size());
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const Eigen::Vector3i& f = faces[i];
    BINPICK_THROW_UNLESS(
        (f.array() >= 0).all() && (f.array() < n).all(),
        "mesh face " << i << " indexes vertex outside [0, " << n << "): " << f.transpose());
  }
}

TriangleMesh MakeBoxMesh(const Eigen::Vector3d& size) {
  BINPICK_THROW_UNLESS((size.array() > 0).all(),
                       "box size must be positive, got " << size.transpose());
  TriangleMesh mesh;
  const Box box{-0.5 * size, 0.5 * size};
  for (const Eigen::Vector3d& c : box.Corners()) mesh.vertices.push_back(c);
  // corner index bits: 1 = +x, 2 = +y, 4 = +z; each face is two counter-clockwise triangles
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.faces.emplace_back(q[0], q[1], q[2]);
    mesh.faces.emplace_back(q[0], q[2], q[3]);
  }
  return mesh;
}

TriangleMesh Transformed(const TriangleMesh& mesh, const Pose& X_AB) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3d& v : out.vertices) v = X_AB * v;
  return out;
}

void Append(TriangleMesh& mesh, const TriangleMesh& other) {
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const Eigen::Vector3i& f : other.faces) mesh.faces.emplace_back(f.array() + offset);
}

}  // namespace binpick::core
