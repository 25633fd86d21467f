#include "app/gui/window.h"

#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include "app/gui/view.h"
#include "app/gui/workbench.h"
#include "app/workflows/stores.h"
#include "render/headless_ui.h"

namespace binpick::app {
namespace {

std::unique_ptr<Workbench> OpenWorkbench(const WorkbenchOptions& a) {
  auto wb = Workbench::Open(a.store, WhoIs(a.by));
  if (!wb) throw std::runtime_error(wb.error());
  return std::move(wb).value();
}

}  // namespace

void RunHeadlessWorkbench(const WorkbenchOptions& a) {
  if (a.store.empty()) throw std::invalid_argument("--headless needs a STORE");
  if (a.snapshot.empty()) throw std::invalid_argument("--headless needs --snapshot out.png");
  const int w = a.width, h = a.height;
  auto wb = OpenWorkbench(a);
  auto ui = MakeHeadlessUi();
  TrialAssetCache assets(wb->store());
  ViewState view;
  if (!wb->visible().empty()) wb->Next();  // the first trial, as the window opens
  if (!a.script.empty()) {
    std::ifstream in(a.script);
    if (!in) throw std::runtime_error("cannot read the script " + a.script);
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      if (auto r = RunScriptLine(*wb, view, line); !r)
        throw std::invalid_argument(a.script + ":" + std::to_string(n) + ": " + r.error());
    }
  }
  // three frames: windows size themselves, the 3D view fits its camera, then the picture
  const render::Image image = ui->Frame(
      w, h, [&] { DrawWorkbench(*wb, view, ui->renderer(), assets); }, 3);
  if (auto r = render::WritePng(a.snapshot, image); !r) throw std::runtime_error(r.error());
}

namespace {

// Ends the ImGui frame and draws it into the window's back buffer; returns the buffer's size.
std::pair<int, int> RenderImGuiFrame(GLFWwindow* window) {
  ImGui::Render();
  int fw = 0, fh = 0;
  glfwGetFramebufferSize(window, &fw, &fh);
  glViewport(0, 0, fw, fh);
  const render::Rgba bg = render::FrameClearColor();
  glClearColor(bg.r, bg.g, bg.b, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  return {fw, fh};
}

// The back buffer as a picture for a PNG: the window's pixels, fully opaque (GL keeps the
// alpha ImGui blended with, which an image viewer would show through)
render::Image OpaqueFramebuffer(int width, int height) {
  render::Image im = render::ReadFramebuffer(width, height);
  for (size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
  return im;
}

// Without a STORE: one window offering to create a demo store; the workbench on it, or null
// when the window was closed.
std::unique_ptr<Workbench> StartScreen(GLFWwindow* window, const WorkbenchOptions& a) {
  const std::string path = "out/gui-demo/store.db";
  std::string error;
  while (!glfwWindowShouldClose(window)) {
    glfwPollEvents();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    const ImVec2 d = ImGui::GetIO().DisplaySize;
    ImGui::SetNextWindowPos(ImVec2(d.x / 2, d.y / 2), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
    ImGui::Begin("binpick", nullptr,
                 ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoCollapse);
    ImGui::TextUnformatted("No store was given (binpick gui STORE opens one).");
    ImGui::Text("Create a demo store at %s and fill it with training-mode picks", path.c_str());
    ImGui::TextUnformatted(
        "from the simulated cell (40 trials, a few minutes; you can watch them arrive)?");
    bool create = ImGui::Button("Create the demo store");
    ImGui::SameLine();
    const bool quit = ImGui::Button("Quit");
    if (!error.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", error.c_str());
    ImGui::End();
    RenderImGuiFrame(window);
    glfwSwapBuffers(window);
    if (quit) return nullptr;
    if (create) {
      std::error_code ec;
      if (!storage::IsStoreUrl(path))
        std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
      auto store = storage::Store::Open(path, storage::Store::Mode::kCreate);
      if (!store) {
        error = store.error();
        continue;
      }
      return std::make_unique<Workbench>(std::move(store).value(), WhoIs(a.by));
    }
  }
  return nullptr;
}

}  // namespace

std::optional<std::pair<int, int>> RunWorkbenchWindow(const WorkbenchOptions& a) {
  std::optional<std::pair<int, int>> written;
  if (std::getenv("DISPLAY") == nullptr && std::getenv("WAYLAND_DISPLAY") == nullptr)
    throw std::runtime_error(
        "no display (DISPLAY is not set): use --headless --snapshot out.png, or binpick report");
  const int w = a.width, h = a.height;
  std::unique_ptr<Workbench> wb;
  if (!a.store.empty()) wb = OpenWorkbench(a);
  if (!glfwInit()) throw std::runtime_error("GLFW could not initialise the display");
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  GLFWwindow* window = glfwCreateWindow(
      w, h, ("binpick: " + storage::ShownLocation(a.store)).c_str(), nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    throw std::runtime_error("GLFW could not open a 3.3 core OpenGL window");
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  render::ApplyImGuiStyle(15);
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  // the backends, the context and the window end however the window's loop ends (a return, a
  // throw), after the renderer of the block below has released its GL objects
  struct Teardown {
    GLFWwindow* window;
    ~Teardown() {
      ImGui_ImplOpenGL3_Shutdown();
      ImGui_ImplGlfw_Shutdown();
      ImGui::DestroyContext();
      glfwDestroyWindow(window);
      glfwTerminate();
    }
  } teardown{window};
  {
    auto renderer = render::Renderer::Create();
    if (!renderer) throw std::runtime_error(renderer.error());
    if (!wb) wb = StartScreen(window, a);
    if (!wb) return written;
    TrialAssetCache assets(wb->store());
    ViewState view;
    view.draw_in_steps = true;
    if (!wb->visible().empty()) wb->Next();
    if (wb->rows().empty()) {
      // a new demo store: fill it from the simulated cell while the operator watches
      view.run.open = true;
      view.run.request.trials = 40;
      view.run.request.fresh_pile = true;
      if (auto r = StartRun(*wb, view.run); !r)
        view.status = r.error();
      else
        view.status = "collecting 40 training-mode trials into " + wb->store().path().string() +
                      "; retrain when they are in";
    }
    int shot = 0, frame = 0;
    while (!glfwWindowShouldClose(window)) {
      ++frame;
      glfwPollEvents();
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      DrawWorkbench(*wb, view, *renderer.value(), assets);
      const auto [fw, fh] = RenderImGuiFrame(window);
      if (view.screenshot_requested) {
        view.screenshot_requested = false;
        const render::Image im = OpaqueFramebuffer(fw, fh);
        const std::string name = "binpick-screenshot-" + std::to_string(++shot) + ".png";
        const auto r = render::WritePng(name, im);
        view.status = r ? "saved " + name : r.error();
      }
      if (a.frames > 0 && frame >= a.frames) {
        if (!a.snapshot.empty()) {
          const render::Image im = OpaqueFramebuffer(fw, fh);
          if (auto r = render::WritePng(a.snapshot, im); !r) throw std::runtime_error(r.error());
          written = std::pair{fw, fh};
        }
        break;
      }
      glfwSwapBuffers(window);
    }
  }
  return written;
}

}  // namespace binpick::app
