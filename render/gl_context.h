#pragma once
/// @file
/// An OpenGL 3.3 core context with no window and no X server: Mesa's surfaceless EGL platform
/// (llvmpipe on a machine without a GPU). The decision and its measurements are in
/// docs/rendering.md. EGL types stay in the .cc.
#include <memory>
#include <string>

#include "core/result.h"

namespace binpick::render {

/// A headless OpenGL context, current on the creating thread from Create until destruction.
/// Draw into framebuffer objects: there is no default framebuffer.
class HeadlessContext {
 public:
  /// Opens the surfaceless EGL display and creates a 3.3 core context. An error value when
  /// EGL, the surfaceless platform or a 3.3 context is unavailable (the message says which).
  static core::Result<std::unique_ptr<HeadlessContext>> Create();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

  /// Makes the context current on the calling thread again.
  void MakeCurrent();

 private:
  struct Impl;
  explicit HeadlessContext(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace binpick::render
