#include "app/report/part_picture.h"

#include <cmath>
#include <numbers>

#include "render/camera.h"
#include "render/gl_context.h"
#include "render/renderer.h"
#include "render/scene.h"

namespace binpick::app {

namespace {

// A closed cylinder about z, centred at the origin, `sides` facets around.
std::shared_ptr<const core::TriangleMesh> CylinderMesh(double radius, double length, int sides) {
  auto m = std::make_shared<core::TriangleMesh>();
  const double h = 0.5 * length;
  m->vertices.emplace_back(0, 0, -h);
  m->vertices.emplace_back(0, 0, h);
  for (int i = 0; i < sides; ++i) {
    const double a = 2 * std::numbers::pi * i / sides;
    m->vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), -h);
    m->vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), h);
  }
  for (int i = 0; i < sides; ++i) {
    const int b0 = 2 + 2 * i, t0 = b0 + 1, b1 = 2 + 2 * ((i + 1) % sides), t1 = b1 + 1;
    m->faces.emplace_back(0, b1, b0);
    m->faces.emplace_back(1, t0, t1);
    m->faces.emplace_back(b0, b1, t1);
    m->faces.emplace_back(b0, t1, t0);
  }
  return m;
}

render::Scene PartScene(const core::PartModel& part) {
  static constexpr float kColours[8][3] = {
      {0.90f, 0.35f, 0.30f}, {0.30f, 0.70f, 0.40f}, {0.30f, 0.55f, 0.90f}, {0.95f, 0.75f, 0.25f},
      {0.65f, 0.40f, 0.85f}, {0.30f, 0.80f, 0.85f}, {0.95f, 0.55f, 0.20f}, {0.85f, 0.45f, 0.70f}};
  render::Scene scene;
  for (std::size_t i = 0; i < part.pieces.size(); ++i) {
    const core::PartPiece& p = part.pieces[i];
    render::MeshItem item;
    item.name = "piece " + std::to_string(i);
    // 1 % smaller than the piece, so that a face it shares with the mesh does not flicker
    // between the two
    const Eigen::Vector3d size = 0.99 * p.size;
    item.mesh = p.shape == core::PartPiece::Shape::kBox ? render::BoxMesh({-0.5 * size, 0.5 * size})
                                                        : CylinderMesh(size.x(), size.z(), 48);
    item.X_WM = p.X_OP;
    const float* c = kColours[i % 8];
    item.color = {c[0], c[1], c[2], 1};
    scene.meshes.push_back(item);
  }
  render::MeshItem mesh;
  mesh.name = part.name;
  mesh.mesh = std::make_shared<const core::TriangleMesh>(part.mesh);
  mesh.color = {0.85f, 0.85f, 0.88f, 0.35f};
  // outlines for a mesh of a few large faces; a tessellated one's (a fan of triangles on every
  // round cap) would hide the pieces behind a fog of lines
  mesh.edges = part.mesh.faces.size() <= 200;
  scene.meshes.push_back(mesh);
  return scene;
}

}  // namespace

core::Result<render::Image> PartPicture(const core::PartModel& part, int view_width,
                                        int view_height) {
  using R = core::Result<render::Image>;
  auto context = render::HeadlessContext::Create();
  if (!context) return R::Error(context.error());
  auto renderer = render::Renderer::Create();
  if (!renderer) return R::Error(renderer.error());
  const render::Scene scene = PartScene(part);
  const core::Box bounds = part.mesh.Bounds();
  const double aspect = static_cast<double>(view_width) / view_height;
  render::OrbitCamera front = render::OrbitCamera::Fit(bounds, render::ViewPreset::kFront, aspect);
  front.Orbit(-45, 0);  // a little from the side, so depth reads
  const render::OrbitCamera top =
      render::OrbitCamera::Fit(bounds, render::ViewPreset::kTop, aspect);
  render::Image out = render::Image::Filled(2 * view_width, view_height, 0, 0, 0);
  int x0 = 0;
  for (const render::OrbitCamera& camera : {front, top}) {
    const render::Image view = renderer.value()->Render(scene, camera, view_width, view_height);
    for (int y = 0; y < view_height; ++y) {
      std::copy_n(view.at(0, y), 4 * view_width, out.at(x0, y));
    }
    x0 += view_width;
  }
  return R::Ok(std::move(out));
}

}  // namespace binpick::app
