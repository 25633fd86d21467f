#pragma once
/// @file
/// The workbench in a GLFW window, or headless over a script of UI actions (`binpick gui`).

#include <optional>
#include <string>
#include <utility>

namespace binpick::app {

/// What the workbench opens on and how.
struct WorkbenchOptions {
  std::string store;     ///< a file or a postgresql:// URL; empty: the window's start screen
  std::string script;    ///< headless: a file of UI actions (docs/gui.md), run before the picture
  std::string snapshot;  ///< the PNG to write (headless: after the script; window: after `frames`)
  int width = 1600, height = 1000;  ///< the window's size [px]
  std::string by;                   ///< the name kept with label changes (empty: $USER)
  int frames = 0;                   ///< window: close after this many frames (0: when closed)
};

/// Runs the script on the store's workbench off-screen (EGL) and writes the window's picture
/// to `options.snapshot`. @throws std::invalid_argument without a store or a snapshot path, or
///   naming a script line that fails; std::runtime_error when the store, the script or EGL
///   cannot be opened, or the PNG cannot be written.
void RunHeadlessWorkbench(const WorkbenchOptions& options);

/// Opens the workbench window and runs it until it is closed (or `options.frames` frames);
/// returns the size of the snapshot written, if one was. @throws std::runtime_error without a
///   display, or when GLFW, OpenGL or the store cannot be opened.
std::optional<std::pair<int, int>> RunWorkbenchWindow(const WorkbenchOptions& options);

}  // namespace binpick::app
