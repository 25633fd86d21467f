#pragma once
/// @file
/// The subcommands of `binpick`. Each Register* adds one to the CLI11 app; its callback throws
/// on failure (main turns that into one line on stderr and exit code 1).

#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "core/discriminator.h"
#include "core/evaluation.h"
#include "core/gripper_model.h"

namespace binpick::app {

void RegisterFeaturesCommand(CLI::App& app);
void RegisterLearnCommands(CLI::App& app);
void RegisterSynthCommands(CLI::App& app);
void RegisterStoreCommands(CLI::App& app);
void RegisterSimCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterPickCommands(CLI::App& app);
void RegisterCurveCommand(CLI::App& app);
void RegisterRenderCommands(CLI::App& app);
void RegisterGuiCommand(CLI::App& app);

/// The assets folder: $BINPICK_ASSETS if set, else the source tree's assets/.
std::filesystem::path AssetsDir();
/// The gripper at `path`, or assets/grippers/hironx.json when `path` is empty.
/// @throws std::runtime_error if the file cannot be read; std::invalid_argument if it is bad.
core::GripperModel LoadGripper(const std::string& path);
/// "66.0 %" for 0.66, "n/a" when empty.
std::string Percent(std::optional<double> rate);
/// The paper-form confusion matrix and its rates as text lines, each prefixed by `indent`.
std::string FormatConfusion(const core::ConfusionMatrix& cm, const std::string& indent);
/// The confusion matrix and its rates as a JSON object text.
std::string ConfusionJson(const core::ConfusionMatrix& cm);

}  // namespace binpick::app
