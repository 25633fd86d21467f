// binpick gui: the workbench in a GLFW window, or headless over a script of UI actions.
#include <iostream>
#include <memory>
#include <string>

#include "app/cli/commands.h"
#include "app/gui/window.h"

namespace binpick::app {
namespace {

struct GuiArgs {
  WorkbenchOptions options;
  bool headless = false;
  std::string size = "1600x1000";
};

}  // namespace

void RegisterGuiCommand(CLI::App& app) {
  auto a = std::make_shared<GuiArgs>();
  CLI::App* cmd = app.add_subcommand(
      "gui",
      "The workbench window: review, relabel (S/F/U, Ctrl+Z), browse (J/K), 3D view of each "
      "trial; --headless runs a script of UI actions and saves the window as PNG");
  cmd->add_option("store", a->options.store,
                  "Store (a file or a postgresql:// URL); without one the window offers to create "
                  "a demo store with the "
                  "simulated cell");
  cmd->add_flag("--headless", a->headless, "No window: render off-screen (EGL), for CI");
  cmd->add_option("--script", a->options.script,
                  "With --headless: a file of UI actions (docs/gui.md)");
  cmd->add_option("--snapshot", a->options.snapshot,
                  "The PNG to write: with --headless after the script, in a window after --frames");
  cmd->add_option("--frames", a->options.frames,
                  "In a window: close after N frames (0: when closed)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--size", a->size, "Window size WxH")->capture_default_str();
  cmd->add_option("--by", a->options.by, "Name recorded with label changes (default $USER)");
  cmd->callback([a] {
    WorkbenchOptions& o = a->options;
    std::tie(o.width, o.height) = ParseSize(a->size, 640, 400);
    if (a->headless) {
      RunHeadlessWorkbench(o);
      std::cout << "wrote " << o.snapshot << " (" << o.width << "x" << o.height << ")\n";
    } else if (const auto written = RunWorkbenchWindow(o)) {
      std::cout << "wrote " << o.snapshot << " (" << written->first << "x" << written->second
                << ")\n";
    }
  });
}

}  // namespace binpick::app
