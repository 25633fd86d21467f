#include "app/workflows/recording_cell.h"

#include <cstdio>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/png.h"
#include "storage/formats.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

ordered_json PoseJson(const core::Pose& X) {
  ordered_json rotation = ordered_json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rotation.push_back(X.linear()(r, c));
  return {{"translation", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"rotation", rotation}};
}

template <typename T>
ordered_json Opt(const std::optional<T>& v) {
  return v ? ordered_json(*v) : ordered_json(nullptr);
}

void Write(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

RecordingCell::RecordingCell(std::unique_ptr<core::RobotCell> inner, fs::path folder)
    : inner_(std::move(inner)), folder_(std::move(folder)) {
  if (fs::exists(folder_ / "cell.json"))
    throw std::runtime_error("--record " + folder_.string() + ": holds a recording already");
  std::error_code ec;
  fs::create_directories(folder_ / "piles", ec);
  if (ec) throw std::runtime_error("--record " + folder_.string() + ": " + ec.message());
  // the store's description of a cell, with the recording's format tag first
  ordered_json j = {{"format", "binpick-cell-recording"}, {"version", 1}};
  const ordered_json cell = ordered_json::parse(storage::CellInfoToJson(inner_->Describe()));
  for (const auto& [key, value] : cell.items()) j[key] = value;
  Write(folder_ / "cell.json", j.dump(2) + "\n");
}

fs::path RecordingCell::PileDir() const {
  char name[16];
  std::snprintf(name, sizeof name, "%04d", pile_);
  return folder_ / "piles" / name;
}

core::Result<core::Unit> RecordingCell::NewPile(uint64_t seed) {
  auto r = inner_->NewPile(seed);
  if (!r) return r;
  ++pile_;
  captures_ = executes_ = 0;
  fs::create_directories(PileDir());
  const auto in_bin = inner_->KnownPartsInBin();
  Write(PileDir() / "pile.json",
        ordered_json({{"seed", seed}, {"in_bin", Opt(in_bin)}}).dump(2) + "\n");
  return r;
}

core::Result<core::DepthImage> RecordingCell::Capture() {
  auto r = inner_->Capture();
  if (!r || pile_ < 0) return r;
  const core::DepthImage& d = r.value();
  const std::string stem = "capture-" + std::to_string(captures_++);
  const std::vector<uint8_t> png = core::EncodeGray16Png(d.camera.width, d.camera.height, d.depth);
  Write(PileDir() / (stem + ".png"), std::string(png.begin(), png.end()));
  Write(PileDir() / (stem + ".json"),
        ordered_json({{"depth_unit", d.depth_unit}, {"X_WC", PoseJson(d.X_WC)}}).dump(2) + "\n");
  return r;
}

core::Result<core::PickOutcome> RecordingCell::Execute(const core::PickRequest& request) {
  auto r = inner_->Execute(request);
  if (!r || pile_ < 0) return r;
  const core::PickOutcome& o = r.value();
  ordered_json contacts = ordered_json::array();
  for (const core::FingerContact& c : o.contacts) {
    contacts.push_back({{"finger", c.finger},
                        {"part", c.part},
                        {"phase", core::PickPhaseName(c.phase)},
                        {"time", c.time},
                        {"peak_force", Opt(c.peak_force)},
                        {"part_moved", Opt(c.part_moved)}});
  }
  std::optional<std::string> lost, stop;
  if (o.lost_phase) lost = std::string(core::PickPhaseName(*o.lost_phase));
  if (o.stop_phase) stop = std::string(core::PickPhaseName(*o.stop_phase));
  const ordered_json j = {{"request",
                           {{"X_WG", PoseJson(request.grasp.X_WG)},
                            {"preshape_opening", request.grasp.preshape_opening},
                            {"grasp_opening", request.grasp.grasp_opening},
                            {"target", request.target}}},
                          {"outcome",
                           {{"success", o.success},
                            {"result", core::PickResultName(o.result)},
                            {"contacts", contacts},
                            {"final_opening", o.final_opening},
                            {"duration", o.duration},
                            {"slip", Opt(o.slip)},
                            {"slip_angle", Opt(o.slip_angle)},
                            {"target_push", Opt(o.target_push)},
                            {"lost_phase", Opt(lost)},
                            {"lost_slip", Opt(o.lost_slip)},
                            {"held_part", o.held_part},
                            {"peak_hand_force", Opt(o.peak_hand_force)},
                            {"approach_shortfall", Opt(o.approach_shortfall)},
                            {"stop_phase", Opt(stop)},
                            {"opening_after_lift", Opt(o.readings.opening_after_lift)},
                            {"held_mass", Opt(o.readings.held_mass)}}},
                          {"in_bin", Opt(inner_->KnownPartsInBin())}};
  Write(PileDir() / ("execute-" + std::to_string(executes_++) + ".json"), j.dump(2) + "\n");
  return r;
}

}  // namespace binpick::app
