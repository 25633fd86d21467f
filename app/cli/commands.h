#pragma once
/// @file
/// The subcommands of `binpick` and the options they share. Each Register* adds one command (or
/// one group) to the CLI11 app; its callback throws on failure (main turns that into one line
/// on stderr and exit code 1).

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <CLI/CLI.hpp>

#include "app/workflows/assets.h"
#include "app/workflows/parallel.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/text.h"

namespace binpick::app {

void RegisterFeaturesCommand(CLI::App& app);
void RegisterLearnCommands(CLI::App& app);
void RegisterOperatingPointCommand(CLI::App& app);
void RegisterSynthCommands(CLI::App& app);
void RegisterStoreCommands(CLI::App& app);
void RegisterExportCommand(CLI::App& app);
void RegisterBopEvalCommand(CLI::App& app);
void RegisterCopyCommand(CLI::App& app);
void RegisterFailureCommands(CLI::App& app);
void RegisterUnpickedCommand(CLI::App& app);
void RegisterSimCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterPickCommands(CLI::App& app);
void RegisterCurveCommand(CLI::App& app);
void RegisterRenderCommands(CLI::App& app);
void RegisterGuiCommand(CLI::App& app);
void RegisterCellCommands(CLI::App& app);
void RegisterSuspectsCommand(CLI::App& app);
void RegisterClearCommands(CLI::App& app);
void RegisterPartCommands(CLI::App& app);

/// A --size value "WxH" in pixels, each side within [min_w, 8192] × [min_h, 8192].
/// @throws std::invalid_argument naming the value otherwise.
std::pair<int, int> ParseSize(const std::string& text, int min_w, int min_h);
/// Adds `--cell URL`: the cell to pick on, a grpc:// URL of a cell server (a real cell's
/// driver, or `binpick cell serve`; docs/robot-cell.md); without it, the simulated cell in
/// process.
void AddCellOption(CLI::App* c, std::string& cell);
/// After parsing, with a remote cell: one worker unless --workers was given, the part type the
/// cell's unless --part-type was given (`part` is cleared), and the simulated arm's options
/// refused (the server sets them). @throws std::invalid_argument naming the option.
void ResolveCellOptions(const CLI::App* c, const std::string& cell, int& workers,
                        std::string& part);
/// Adds `--workers N` (at least 1; default: the machine's cores) to a command that runs trials
/// or repeats in parallel.
void AddWorkersOption(CLI::App* c, int& workers, const std::string& help);
/// Adds --arm-force-limit and --collision-stop (forces >= 0 N; 0: none) to a command.
void AddArmOptions(CLI::App* c, ArmLimits& arm);
/// Adds --perception cloud|frame (default: kDefaultPerception).
void AddPerceptionOption(CLI::App* c, Perception& perception);
/// A --features value: nullopt for "paper", else the extra set a model reads after the paper's.
/// @throws std::invalid_argument naming the value for any other.
std::optional<core::ExtraFeatures> ParseModelFeatures(const std::string& name);
/// --outcome-sensor truth|width|width+weight (core::kOutcomeSensorNames).
void AddOutcomeSensorOption(CLI::App* c, core::OutcomeSensor& sensor);

}  // namespace binpick::app
