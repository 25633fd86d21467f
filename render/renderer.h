#pragma once
/// @file
/// binpick's 3D renderer: OpenGL 3.3 core, drawing a Scene through an OrbitCamera into an
/// off-screen multisampled framebuffer. The same code serves the GUI's 3D view (a GLFW
/// window's context) and headless snapshots (HeadlessContext), so both give the same pixels.
/// GL types stay in the .cc.
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "core/result.h"
#include "render/camera.h"
#include "render/image.h"
#include "render/scene.h"

namespace binpick::render {

/// How to draw one frame: in full, or cheaper for frames while the camera moves.
struct DrawOptions {
  /// > 0: at most this many points over all layers, each layer its share, as an even and
  /// deterministic subset (the same one every time); 0 draws every point.
  int point_budget = 0;
  /// false: one sample per pixel instead of the renderer's multisampling.
  bool antialias = true;

  /// The options for frames while the user drags the view: 8,000 points, no multisampling
  /// (the GUI draws these frames at half size and shows them magnified). On Mesa's software
  /// rasteriser a point costs about 0.5 µs and 4× multisampling about 5 ms a frame at
  /// 730×920 (docs/performance.md).
  static DrawOptions Interactive() { return {8000, false}; }
};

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
  /// The scene's buffers stay on the GPU while its `revision` is the same non-zero number.
  /// `options` may make the frame cheaper (fewer points, no multisampling) for frames while
  /// the camera moves.
  /// @throws std::invalid_argument for a size outside 1…8192 or a negative point budget.
  unsigned Draw(const Scene& scene, const OrbitCamera& camera, int width, int height,
                const DrawOptions& options = {});
  /// The same picture as Draw(scene, camera, width, height) with default options, spread over
  /// calls so that a window keeps its frame rate, each call one bounded piece in the picture's
  /// order: the clear and the opaque meshes; then `points_per_step` points a call; the lines
  /// and outlines; the translucent items, three a call; the box outlines and the resolve.
  /// Returns the texture when the picture is complete (and
  /// again on later calls, drawing nothing), empty before. A call with another scene revision,
  /// camera or size starts over; Draw with antialiasing in between starts it over too.
  /// @throws std::invalid_argument for a size outside 1…8192, points_per_step < 1, or a scene
  ///   without a revision.
  std::optional<unsigned> DrawInSteps(const Scene& scene, const OrbitCamera& camera, int width,
                                      int height, int points_per_step);
  /// Draw, then the pixels read back (top row first).
  Image Render(const Scene& scene, const OrbitCamera& camera, int width, int height,
               const DrawOptions& options = {});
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
