// The one translation unit that includes EGL.
#include "render/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>

#include <mutex>
#include <string>

#include "core/error.h"

namespace binpick::render {

struct HeadlessContext::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
};

namespace {
// EGL displays are per process: the last context alive terminates it
std::mutex display_mutex;
int display_users = 0;

std::string EglError(const std::string& what) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04x", static_cast<unsigned>(eglGetError()));
  return what + " failed (EGL error " + buf + ")";
}
}  // namespace

core::Result<std::unique_ptr<HeadlessContext>> HeadlessContext::Create() {
  using R = core::Result<std::unique_ptr<HeadlessContext>>;
  auto impl = std::make_unique<Impl>();
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr)
    return R::Error("EGL has no eglGetPlatformDisplayEXT: install libegl1 and libegl-mesa0");
  impl->display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (impl->display == EGL_NO_DISPLAY)
    return R::Error("Mesa's surfaceless EGL platform is unavailable (libegl-mesa0)");
  std::lock_guard lock(display_mutex);
  EGLint major = 0, minor = 0;
  if (!eglInitialize(impl->display, &major, &minor)) return R::Error(EglError("eglInitialize"));
  auto fail = [&](const std::string& message) {
    if (display_users == 0) eglTerminate(impl->display);
    return R::Error(message);
  };
  if (!eglBindAPI(EGL_OPENGL_API)) return fail(EglError("eglBindAPI(OpenGL)"));
  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_NONE};
  EGLConfig config = nullptr;
  EGLint n = 0;
  // surfaceless: any config will do, the context draws only into framebuffer objects
  if (!eglChooseConfig(impl->display, config_attribs, &config, 1, &n) || n < 1) {
    if (!eglGetConfigs(impl->display, &config, 1, &n) || n < 1)
      return fail(EglError("eglChooseConfig"));
  }
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                    3,
                                    EGL_CONTEXT_MINOR_VERSION,
                                    3,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                    EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                    EGL_NONE};
  impl->context = eglCreateContext(impl->display, config, EGL_NO_CONTEXT, context_attribs);
  if (impl->context == EGL_NO_CONTEXT) return fail(EglError("eglCreateContext(3.3 core)"));
  if (!eglMakeCurrent(impl->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl->context)) {
    eglDestroyContext(impl->display, impl->context);
    return fail(EglError("eglMakeCurrent(surfaceless)"));
  }
  ++display_users;
  return R::Ok(std::unique_ptr<HeadlessContext>(new HeadlessContext(std::move(impl))));
}

HeadlessContext::HeadlessContext(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HeadlessContext::~HeadlessContext() {
  eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(impl_->display, impl_->context);
  std::lock_guard lock(display_mutex);
  if (--display_users == 0) eglTerminate(impl_->display);
}

void HeadlessContext::MakeCurrent() {
  BINPICK_DEMAND(eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context));
}

}  // namespace binpick::render
