// binpick gui: the workbench in a GLFW window, or headless over a script of UI actions.
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "app/commands.h"
#include "app/gui_view.h"
#include "app/store_util.h"
#include "app/workbench.h"
#include "render/headless_ui.h"

namespace binpick::app {
namespace {

struct GuiArgs {
  std::string store;
  bool headless = false;
  std::string script;
  std::string snapshot;
  std::string size = "1600x1000";
  std::string by;
  int frames = 0;
};

std::unique_ptr<Workbench> OpenWorkbench(const GuiArgs& a) {
  auto wb = Workbench::Open(a.store, WhoIs(a.by));
  if (!wb) throw std::runtime_error(wb.error());
  return std::move(wb).value();
}

void RunHeadless(const GuiArgs& a) {
  if (a.store.empty()) throw std::invalid_argument("--headless needs a STORE");
  if (a.snapshot.empty()) throw std::invalid_argument("--headless needs --snapshot out.png");
  const auto [w, h] = ParseSize(a.size, 640, 400);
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
  std::cout << "wrote " << a.snapshot << " (" << w << "x" << h << ")\n";
}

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

// Without a STORE: one window offering to create a demo store; the workbench on it, or null
// when the window was closed.
std::unique_ptr<Workbench> StartScreen(GLFWwindow* window, const GuiArgs& a) {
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

void RunWindow(const GuiArgs& a) {
  if (std::getenv("DISPLAY") == nullptr && std::getenv("WAYLAND_DISPLAY") == nullptr)
    throw std::runtime_error(
        "no display (DISPLAY is not set): use --headless --snapshot out.png, or binpick report");
  const auto [w, h] = ParseSize(a.size, 640, 400);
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
  {
    auto renderer = render::Renderer::Create();
    if (!renderer) throw std::runtime_error(renderer.error());
    if (!wb) wb = StartScreen(window, a);
    if (!wb) {
      ImGui_ImplOpenGL3_Shutdown();
      ImGui_ImplGlfw_Shutdown();
      ImGui::DestroyContext();
      glfwDestroyWindow(window);
      glfwTerminate();
      return;
    }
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
        render::Image im = render::ReadFramebuffer(fw, fh);
        for (size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
        const std::string name = "binpick-screenshot-" + std::to_string(++shot) + ".png";
        const auto r = render::WritePng(name, im);
        view.status = r ? "saved " + name : r.error();
      }
      if (a.frames > 0 && frame >= a.frames) {
        if (!a.snapshot.empty()) {
          render::Image im = render::ReadFramebuffer(fw, fh);
          for (size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
          if (auto r = render::WritePng(a.snapshot, im); !r) throw std::runtime_error(r.error());
          std::cout << "wrote " << a.snapshot << " (" << fw << "x" << fh << ")\n";
        }
        break;
      }
      glfwSwapBuffers(window);
    }
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
}

}  // namespace

void RegisterGuiCommand(CLI::App& app) {
  auto a = std::make_shared<GuiArgs>();
  CLI::App* cmd = app.add_subcommand(
      "gui",
      "The workbench window: review, relabel (S/F/U, Ctrl+Z), browse (J/K), 3D view of each "
      "trial; --headless runs a script of UI actions and saves the window as PNG");
  cmd->add_option("store", a->store,
                  "Store (a file or a postgresql:// URL); without one the window offers to create "
                  "a demo store with the "
                  "simulated cell");
  cmd->add_flag("--headless", a->headless, "No window: render off-screen (EGL), for CI");
  cmd->add_option("--script", a->script, "With --headless: a file of UI actions (docs/gui.md)");
  cmd->add_option("--snapshot", a->snapshot,
                  "The PNG to write: with --headless after the script, in a window after --frames");
  cmd->add_option("--frames", a->frames, "In a window: close after N frames (0: when closed)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--size", a->size, "Window size WxH")->capture_default_str();
  cmd->add_option("--by", a->by, "Name recorded with label changes (default $USER)");
  cmd->callback([a] {
    if (a->headless)
      RunHeadless(*a);
    else
      RunWindow(*a);
  });
}

}  // namespace binpick::app
