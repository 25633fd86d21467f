#include "render/scene.h"

#include <atomic>
#include <stdexcept>

namespace binpick::render {
namespace {

void Grow(core::Box& b, bool& any, const Eigen::Vector3d& p) {
  if (!p.allFinite()) return;
  if (!any) {
    b.lo = b.hi = p;
    any = true;
  } else {
    b.lo = b.lo.cwiseMin(p);
    b.hi = b.hi.cwiseMax(p);
  }
}

std::vector<Eigen::Vector3d> Corners(const core::Box& box) {
  std::vector<Eigen::Vector3d> c;
  for (int i = 0; i < 8; ++i)
    c.emplace_back(i & 1 ? box.hi.x() : box.lo.x(), i & 2 ? box.hi.y() : box.lo.y(),
                   i & 4 ? box.hi.z() : box.lo.z());
  return c;
}

}  // namespace

core::Box Scene::Bounds() const {
  core::Box b;
  bool any = false;
  for (const auto& layer : points)
    for (const auto& p : layer.points) Grow(b, any, p.cast<double>());
  for (const auto& layer : lines)
    for (const auto& p : layer.ends) Grow(b, any, p.cast<double>());
  for (const auto& m : meshes)
    if (m.mesh)
      for (const auto& v : m.mesh->vertices) Grow(b, any, m.X_WM * v);
  for (const auto& box : boxes)
    for (const auto& c : Corners(box.box_F)) Grow(b, any, box.X_WF * c);
  if (!any) throw std::invalid_argument("the scene is empty: it has no bounds");
  return b;
}

uint64_t NewSceneRevision() {
  static std::atomic<uint64_t> next{1};
  return next++;
}

LineLayer AxesLayer(const std::string& name, const core::Pose& X_WF, double length,
                    float width_px) {
  LineLayer l;
  l.name = name;
  l.width_px = width_px;
  const Eigen::Vector3f o = X_WF.translation().cast<float>();
  for (int k = 0; k < 3; ++k) {
    l.ends.push_back(o);
    l.ends.push_back((X_WF * (length * Eigen::Vector3d::Unit(k))).cast<float>());
  }
  l.colors = {{0.95f, 0.25f, 0.2f, 1}, {0.3f, 0.85f, 0.3f, 1}, {0.3f, 0.5f, 1.0f, 1}};
  return l;
}

std::vector<Eigen::Vector3f> BoxEdges(const core::Box& box_F, const core::Pose& X_WF) {
  const auto c = Corners(box_F);
  std::vector<Eigen::Vector3f> ends;
  for (int i = 0; i < 8; ++i)
    for (int bit = 1; bit < 8; bit <<= 1)
      if ((i & bit) == 0) {
        ends.push_back((X_WF * c[static_cast<size_t>(i)]).cast<float>());
        ends.push_back((X_WF * c[static_cast<size_t>(i | bit)]).cast<float>());
      }
  return ends;
}

std::shared_ptr<const core::TriangleMesh> BoxMesh(const core::Box& b) {
  auto m = std::make_shared<core::TriangleMesh>(core::MakeBoxMesh(b.hi - b.lo));
  for (auto& v : m->vertices) v += (b.lo + b.hi) / 2;
  return m;
}

}  // namespace binpick::render
