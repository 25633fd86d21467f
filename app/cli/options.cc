#include <cmath>
#include <regex>
#include <string>

#include "app/cell_rpc/grpc_cell.h"
#include "app/cli/commands.h"
#include "core/numbers.h"

namespace binpick::app {

void AddCellOption(CLI::App* c, std::string& cell) {
  c->add_option("--cell", cell,
                "The cell: grpc://HOST:PORT (grpcs:// for TLS; ?timeout=SECONDS) of a cell "
                "server, a real cell's driver or 'binpick cell serve' (docs/robot-cell.md); "
                "default: the simulated cell in this process")
      ->check([](const std::string& url) -> std::string {
        const auto endpoint = cell_rpc::ParseCellUrl(url);
        return endpoint ? "" : endpoint.error();
      });
}

void ResolveCellOptions(const CLI::App* c, const std::string& cell, int& workers,
                        std::string& part) {
  if (cell.empty()) return;
  for (const char* sim_only : {"--arm-force-limit", "--collision-stop"}) {
    if (c->count(sim_only) > 0) {
      throw std::invalid_argument(std::string(sim_only) + " with --cell " + cell +
                                  ": the arm's limits are the cell's (binpick cell serve " +
                                  sim_only + ")");
    }
  }
  if (c->count("--workers") == 0) workers = 1;
  if (c->count("--part-type") == 0) part.clear();
}

void AddWorkersOption(CLI::App* c, int& workers, const std::string& help) {
  c->add_option("--workers", workers,
                help + " (default: the machine's cores, here " + std::to_string(workers) + ")")
      ->check(CLI::PositiveNumber);
}

std::pair<int, int> ParseSize(const std::string& text, int min_w, int min_h) {
  std::smatch m;
  static const std::regex re(R"((\d{1,5})x(\d{1,5}))");
  if (!std::regex_match(text, m, re))
    throw std::invalid_argument("--size must be WxH in pixels, e.g. 1024x768; got " + text);
  const int w = std::stoi(m[1]), h = std::stoi(m[2]);
  if (w < min_w || h < min_h || w > 8192 || h > 8192)
    throw std::invalid_argument("--size must be within " + std::to_string(min_w) + "x" +
                                std::to_string(min_h) + " and 8192x8192, got " + text);
  return {w, h};
}

namespace {

// a force in newtons, >= 0 (0: none), named in the error otherwise
const CLI::Validator kForce(
    [](const std::string& text) -> std::string {
      if (const auto v = core::ParseNumber(text); v && *v >= 0) return "";
      return "must be a force >= 0 N (0: none), got " + text;
    },
    "NEWTONS");

}  // namespace

void AddArmOptions(CLI::App* c, ArmLimits& arm) {
  c->add_option("--arm-force-limit", arm.force_limit,
                "The simulated arm pushes the hand with at most this many newtons on the "
                "approach: where it meets more, the hand stalls and closes short of the grasp; "
                "0: no limit (docs/robot-cell.md)")
      ->check(kForce)
      ->capture_default_str();
  c->add_option("--collision-stop", arm.collision_stop,
                "The simulated arm stops and abandons the pick (result blocked) when the "
                "external force on the hand exceeds this many newtons; 0: no stop "
                "(docs/robot-cell.md)")
      ->check(kForce)
      ->capture_default_str();
}

void AddPerceptionOption(CLI::App* c, Perception& perception) {
  c->add_option_function<std::string>(
       "--perception",
       [&perception](const std::string& name) { perception = *ParsePerception(name); },
       "frame: the depth frame segmented by its pixel grid, poses judged by the whole frame (far "
       "more parts found right and fewer wrong; its decision takes about 5x as long); cloud: "
       "Euclidean clusters, poses judged by their segment alone (the paper's way; "
       "docs/perception.md)")
      ->check(CLI::IsMember(kPerceptionNames.Names()))
      ->default_str(std::string(PerceptionName(perception)));
}

std::optional<core::ExtraFeatures> ParseModelFeatures(const std::string& name) {
  if (name == "paper") return std::nullopt;
  const auto set = core::ParseExtraFeatures(name);
  if (!set || !core::AppendsToPaperHistogram(*set)) {
    throw std::invalid_argument("--features '" + name +
                                "' is not one of paper, along-width, below-tips, palm");
  }
  return set;
}

void AddOutcomeSensorOption(CLI::App* c, core::OutcomeSensor& sensor) {
  c->add_option_function<std::string>(
       "--outcome-sensor",
       [&sensor](const std::string& name) { sensor = *core::kOutcomeSensorNames.Parse(name); },
       "How the simulated cell labels each pick: width, the fingers' opening after the lift "
       "(what every electric gripper reports); width+weight, and the mass in the hand at the "
       "end of the transfer; truth, the simulator's judgement, which no real cell has. The "
       "simulator's judgement is stored apart either way (docs/robot-cell.md#the-outcome-sensor)")
      ->check(CLI::IsMember(core::kOutcomeSensorNames.Names()))
      ->default_str(std::string(core::kOutcomeSensorNames.Name(sensor)));
}

}  // namespace binpick::app
