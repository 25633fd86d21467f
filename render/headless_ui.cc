#include "render/headless_ui.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <cstdint>
#include <filesystem>

#include "core/error.h"

namespace binpick::render {

void ApplyImGuiStyle(float font_px) {
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.LogFilename = nullptr;
  io.Fonts->Clear();
  if (std::filesystem::exists(BINPICK_FONT_FILE)) {
    io.Fonts->AddFontFromFileTTF(BINPICK_FONT_FILE, font_px);
  } else {
    ImFontConfig config;
    config.SizePixels = font_px;
    io.Fonts->AddFontDefault(&config);
  }
  ImGui::StyleColorsDark();
  ImGuiStyle& style = ImGui::GetStyle();
  style.WindowRounding = 3;
  style.FrameRounding = 2;
  style.WindowBorderSize = 1;
}

void* TextureId(unsigned gl_texture) {
  return reinterpret_cast<void*>(static_cast<intptr_t>(gl_texture));
}

Rgba FrameClearColor() {
  const ImVec4 bg = ImGui::GetStyle().Colors[ImGuiCol_WindowBg];
  return {bg.x, bg.y, bg.z, 1};
}

void OpaqueImage(unsigned gl_texture, float width, float height) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddCallback([](const ImDrawList*, const ImDrawCmd*) { glDisable(GL_BLEND); }, nullptr);
  ImGui::Image(TextureId(gl_texture), ImVec2(width, height), ImVec2(0, 1), ImVec2(1, 0));
  dl->AddCallback(ImDrawCallback_ResetRenderState, nullptr);
}

struct HeadlessUi::Impl {
  std::unique_ptr<HeadlessContext> context;
  ImGuiContext* imgui = nullptr;
  std::unique_ptr<Renderer> renderer;
  GLuint fbo = 0, color = 0;
  int width = 0, height = 0;

  void Resize(int w, int h) {
    if (w == width && h == height) return;
    if (fbo != 0) {
      glDeleteFramebuffers(1, &fbo);
      glDeleteRenderbuffers(1, &color);
    }
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    BINPICK_DEMAND(glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
    width = w;
    height = h;
  }
};

core::Result<std::unique_ptr<HeadlessUi>> HeadlessUi::Create(float font_px) {
  using R = core::Result<std::unique_ptr<HeadlessUi>>;
  auto context = HeadlessContext::Create();
  if (!context) return R::Error(context.error());
  auto impl = std::make_unique<Impl>();
  impl->context = std::move(context).value();
  auto renderer = Renderer::Create();
  if (!renderer) return R::Error(renderer.error());
  impl->renderer = std::move(renderer).value();
  IMGUI_CHECKVERSION();
  impl->imgui = ImGui::CreateContext();
  ImGui::SetCurrentContext(impl->imgui);
  ApplyImGuiStyle(font_px);
  if (!ImGui_ImplOpenGL3_Init("#version 330 core")) {
    ImGui::DestroyContext(impl->imgui);
    return R::Error("Dear ImGui's OpenGL3 backend failed to initialise on the headless context");
  }
  return R::Ok(std::unique_ptr<HeadlessUi>(new HeadlessUi(std::move(impl))));
}

HeadlessUi::HeadlessUi(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HeadlessUi::~HeadlessUi() {
  impl_->context->MakeCurrent();
  ImGui::SetCurrentContext(impl_->imgui);
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext(impl_->imgui);
  if (impl_->fbo != 0) {
    glDeleteFramebuffers(1, &impl_->fbo);
    glDeleteRenderbuffers(1, &impl_->color);
  }
  impl_->renderer.reset();
}

Renderer& HeadlessUi::renderer() { return *impl_->renderer; }

Image HeadlessUi::Frame(int width, int height, const std::function<void()>& draw, int frames,
                        bool read_back) {
  BINPICK_THROW_UNLESS(width >= 1 && height >= 1 && width <= 8192 && height <= 8192,
                       "frame size must be within 1..8192, got " << width << "x" << height);
  BINPICK_THROW_UNLESS(frames >= 1, "frames must be >= 1, got " << frames);
  impl_->context->MakeCurrent();
  ImGui::SetCurrentContext(impl_->imgui);
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(static_cast<float>(width), static_cast<float>(height));
  io.DisplayFramebufferScale = ImVec2(1, 1);
  io.DeltaTime = 1.0f / 60;
  for (int i = 0; i < frames; ++i) {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui::NewFrame();
    try {
      draw();
    } catch (...) {
      // close the frame so that the next one can start, then pass the error on
      ImGui::EndFrame();
      throw;
    }
    ImGui::Render();
  }
  impl_->Resize(width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->fbo);
  glViewport(0, 0, width, height);
  const Rgba bg = FrameClearColor();
  glClearColor(bg.r, bg.g, bg.b, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  if (!read_back) {
    glFinish();
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    return {};
  }
  Image im = ReadFramebuffer(width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  // ImGui blends alpha into the target too: the picture is opaque
  for (size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
  return im;
}

}  // namespace binpick::render
