// binpick: the command line of the workbench. Exit codes: 0 success, 1 failure (one line on
// stderr), 2 usage error.
#include <cstdio>
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "app/cli/commands.h"
#include "core/version.h"
#include "storage/store.h"

int main(int argc, char** argv) try {
  CLI::App app{"binpick: learning-based randomized bin-picking workbench (Harada et al.)",
               "binpick"};
  app.require_subcommand(1);
  app.set_version_flag("--version", binpick::core::VersionString());
  binpick::app::RegisterFeaturesCommand(app);
  binpick::app::RegisterLearnCommands(app);
  binpick::app::RegisterOperatingPointCommand(app);
  binpick::app::RegisterSynthCommands(app);
  binpick::app::RegisterStoreCommands(app);
  binpick::app::RegisterExportCommand(app);
  binpick::app::RegisterBopEvalCommand(app);
  binpick::app::RegisterCopyCommand(app);
  binpick::app::RegisterFailureCommands(app);
  binpick::app::RegisterUnpickedCommand(app);
  binpick::app::RegisterSimCommands(app);
  binpick::app::RegisterDemoCommand(app);
  binpick::app::RegisterPickCommands(app);
  binpick::app::RegisterCurveCommand(app);
  binpick::app::RegisterRenderCommands(app);
  binpick::app::RegisterGuiCommand(app);
  binpick::app::RegisterCellCommands(app);
  binpick::app::RegisterSuspectsCommand(app);
  binpick::app::RegisterClearCommands(app);
  binpick::app::RegisterPartCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "binpick: " << e.what() << "\n"
              << "Run 'binpick --help' or 'binpick COMMAND --help' for usage.\n";
    return 2;
  } catch (const std::exception& e) {
    // a store's password never reaches the terminal or a log, whichever message names it
    std::cerr << "binpick: error: " << binpick::storage::ShownLocation(e.what()) << "\n";
    return 1;
  }
  return 0;
} catch (const std::exception& e) {
  // setting up the commands failed: still one line and exit code 1
  std::cerr << "binpick: error: " << e.what() << "\n";
  return 1;
}
