#pragma once
/// @file
/// A cell that records what another cell says into a folder: the description, every depth
/// frame as a 16-bit PNG and every outcome as JSON (docs/robot-cell.md#recordings). The
/// template server app/cell_rpc/python/recorded_cell.py serves such a folder back.

#include <filesystem>
#include <memory>

#include "core/robot_cell.h"

namespace binpick::app {

/// Passes every call to `inner` and writes what comes back. Layout:
/// `cell.json`; `piles/NNNN/capture-K.png` and `capture-K.json` (unit, camera pose);
/// `piles/NNNN/execute-K.json` (the request's grasp and the outcome, with the pile after it).
class RecordingCell final : public core::RobotCell {
 public:
  /// Writes cell.json. @throws std::runtime_error when the folder cannot be written or holds a
  ///   recording already.
  RecordingCell(std::unique_ptr<core::RobotCell> inner, std::filesystem::path folder);
  std::string name() const override { return inner_->name(); }
  const core::GripperModel& gripper() const override { return inner_->gripper(); }
  core::CellInfo Describe() const override { return inner_->Describe(); }
  core::Result<core::DepthImage> Capture() override;
  core::Result<core::PickOutcome> Execute(const core::PickRequest& request) override;
  core::Result<core::Unit> NewPile(uint64_t seed) override;
  std::optional<std::vector<bool>> KnownPartsInBin() const override {
    return inner_->KnownPartsInBin();
  }
  std::optional<core::CaptureTruth> LastCaptureTruth() const override {
    return inner_->LastCaptureTruth();
  }
  void Cancel() override { inner_->Cancel(); }
  void SetPhaseObserver(std::function<void(core::PickPhase, double)> o) override {
    inner_->SetPhaseObserver(std::move(o));
  }

 private:
  std::filesystem::path PileDir() const;
  std::unique_ptr<core::RobotCell> inner_;
  std::filesystem::path folder_;
  int pile_ = -1, captures_ = 0, executes_ = 0;
};

}  // namespace binpick::app
