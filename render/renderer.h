#pragma once
/// @file
/// binpick's 3D renderer: OpenGL 3.3 core, drawing a Scene through an OrbitCamera into an
/// off-screen multisampled framebuffer. The same code serves the GUI's 3D view (a GLFW
/// window's context) and headless snapshots (HeadlessContext), so both give the same pixels.
/// GL types stay in the .cc.
#include <memory>
#include <utility>
#include <vector>

#include "core/result.h"
#include "render/camera.h"
#include "render/image.h"
#include "render/scene.h"

namespace binpick::render {

/// Draws scenes on the OpenGL context current at creation; use it only with that context.
class Renderer {
 public:
  /// Compiles the shaders on the current context. An error value when there is no current
  /// context or it is older than 3.3.
  /// @throws std::invalid_argument unless `msaa_samples` is 1, 2, 4 or 8.
  static core::Result<std::unique_ptr<Renderer>> Create(int msaa_samples = 4);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws `scene` at width × height pixels and returns the GL texture name holding the
  /// result (bottom row first, as GL stores it; valid until the next Draw). Meshes with alpha
  /// 1 are drawn first, then points and lines, then translucent meshes and boxes far to near.
  /// @throws std::invalid_argument for a size outside 1…8192.
  unsigned Draw(const Scene& scene, const OrbitCamera& camera, int width, int height);
  /// Draw, then the pixels read back (top row first).
  Image Render(const Scene& scene, const OrbitCamera& camera, int width, int height);
  /// The pixels of the last Draw (top row first); empty before the first.
  Image ReadBack() const;

 private:
  struct Impl;
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The edges of `mesh` where the faces meet at more than `min_angle` [rad], and the boundary
/// edges: the outline drawn for MeshItem::edges (flat faces' diagonals left out).
std::vector<std::pair<int, int>> FeatureEdges(const core::TriangleMesh& mesh,
                                              double min_angle = 0.35);

/// Reads the currently bound framebuffer's colour (top row first).
Image ReadFramebuffer(int width, int height);

}  // namespace binpick::render
