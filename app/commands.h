#pragma once
/// @file
/// The subcommands of `binpick`. Each Register* adds one to the CLI11 app; its callback throws
/// on failure (main turns that into one line on stderr and exit code 1).

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <CLI/CLI.hpp>

#include "core/discriminator.h"
#include "core/evaluation.h"
#include "core/gripper_model.h"
#include "core/robot_cell.h"

namespace binpick::storage {
struct PartPoseRecord;
}

namespace binpick::app {

void RegisterFeaturesCommand(CLI::App& app);
void RegisterLearnCommands(CLI::App& app);
void RegisterOperatingPointCommand(CLI::App& app);
void RegisterSynthCommands(CLI::App& app);
void RegisterStoreCommands(CLI::App& app);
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

/// The assets folder: $BINPICK_ASSETS if set, else the source tree's assets/.
std::filesystem::path AssetsDir();
/// The gripper at `path`, or assets/grippers/hironx.json when `path` is empty.
/// @throws std::runtime_error if the file cannot be read; std::invalid_argument if it is bad.
core::GripperModel LoadGripper(const std::string& path);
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
/// The machine's cores (at least 1): the default number of workers.
int DefaultWorkers();
/// Runs `fn(i)` for i = 0 … n − 1 on `workers` threads, with a progress bar named `what` on a
/// terminal. The first exception stops the items not yet begun; its message is rethrown as
/// std::runtime_error once every thread has ended.
void ForEachInParallel(size_t n, int workers, const std::string& what,
                       const std::function<void(size_t)>& fn);
/// Adds `--workers N` (at least 1; default: the machine's cores) to a command that runs trials
/// or repeats in parallel.
void AddWorkersOption(CLI::App* c, int& workers, const std::string& help);
/// What the arm felt in a pick, for a person: "the hand met at most 23.4 N, stalled 7.1 mm
/// short of the grasp; the collision stop tripped during approach". Empty when the cell
/// measured none of it. `hand_force` [N], `shortfall` [m].
std::string ArmText(std::optional<double> hand_force, std::optional<double> shortfall,
                    std::optional<core::PickPhase> stop_phase);
/// An estimated pose's gates for a person: "accepted: error 1.2 mm, inliers 96 %, seen through
/// 1 %, 0.0 mm out of the bin" or "rejected by error, ambiguous: error 8.1 mm, …"; a pose stored
/// before the gates were kept says "rejected (gates not stored)". Values it lacks are left out.
std::string PoseText(const storage::PartPoseRecord& pose);
/// "66.0 %" for 0.66, "n/a" when empty.
std::string Percent(std::optional<double> rate);
/// "58.3 % [32.0, 80.7] of 12": the rate of `k` in `n` with its Wilson 95 % interval (in
/// points); "n/a of 0" when n is 0.
std::string RateText(int k, int n);
/// "+7.0 points, p = 0.56": `k1` of `n1` against `k2` of `n2` by the pooled two-proportion
/// z-test (core::CompareProportions), two-sided.
std::string DifferenceText(int k1, int n1, int k2, int n2);
/// The paper-form confusion matrix and its rates (each with its Wilson 95 % interval) as text
/// lines, each prefixed by `indent`.
std::string FormatConfusion(const core::ConfusionMatrix& cm, const std::string& indent);
/// The confusion matrix and its rates as a JSON object text.
std::string ConfusionJson(const core::ConfusionMatrix& cm);
/// The cross-validated confusion matrix in a stored model's cv_json (its "confusion" object, as
/// ConfusionJson wrote it); empty when the model was not cross-validated.
/// @throws nlohmann::json::exception for text that is not JSON.
std::optional<core::ConfusionMatrix> CrossValidatedConfusion(const std::string& cv_json);

}  // namespace binpick::app
