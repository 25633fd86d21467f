#pragma once
/// @file
/// Dear ImGui frames drawn with no display: the report's charts and the GUI's headless
/// snapshots come from the same ImGui code as the window. Owns a HeadlessContext, an ImGui
/// context with binpick's style, ImGui's OpenGL3 backend and a Renderer on that context.
#include <functional>
#include <memory>

#include "core/result.h"
#include "render/gl_context.h"
#include "render/image.h"
#include "render/renderer.h"
#include "render/scene.h"

namespace binpick::render {

/// binpick's ImGui look, for the window and headless alike: DejaVu Sans at `font_px` (ImGui's
/// built-in font when the file is missing), dark colours. Call after ImGui::CreateContext.
void ApplyImGuiStyle(float font_px = 15);

/// Off-screen ImGui frames. One per thread; it makes its context current on creation.
class HeadlessUi {
 public:
  /// An error value when no headless OpenGL 3.3 context can be made (see HeadlessContext).
  static core::Result<std::unique_ptr<HeadlessUi>> Create(float font_px = 15);
  ~HeadlessUi();
  HeadlessUi(const HeadlessUi&) = delete;
  HeadlessUi& operator=(const HeadlessUi&) = delete;

  /// The 3D renderer on this context (its textures can be drawn with ImGui::Image or
  /// AddImage, v flipped).
  Renderer& renderer();
  /// Runs `frames` ImGui frames of width × height pixels, each calling `draw` between
  /// NewFrame and Render (with a fixed 1/60 s time step and no input), and returns the last
  /// frame's pixels. Windows that size themselves need two frames to settle.
  /// An exception from `draw` ends the frame and propagates: the next Frame works.
  /// Without `read_back` it waits for the GPU to finish and returns an empty image (for
  /// timing frames as a window would draw them).
  /// @throws std::invalid_argument for a size outside 1…8192 or frames < 1.
  Image Frame(int width, int height, const std::function<void()>& draw, int frames = 2,
              bool read_back = true);

 private:
  struct Impl;
  explicit HeadlessUi(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The colour a frame is cleared to before ImGui draws (the style's window background, opaque):
/// windows drawn with ImGuiWindowFlags_NoBackground look the same as others over it, and a
/// software rasteriser is spared filling their area twice. The window and HeadlessUi both use
/// it. Call with an ImGui context current.
Rgba FrameClearColor();

/// The ImTextureID of a GL texture name (for ImGui::Image with a Renderer's texture).
void* TextureId(unsigned gl_texture);

/// Draws a Renderer texture as an opaque ImGui item of `size` pixels at the cursor (v flipped,
/// as ImGui::Image with uv (0,1)-(1,0)), with blending off for it: the 3D view covers most of
/// the window, and a software rasteriser fills an unblended quad markedly faster. The texture's
/// alpha is ignored. For ImGui's OpenGL3 backend (it restores its state after the item).
void OpaqueImage(unsigned gl_texture, float width, float height);

}  // namespace binpick::render
