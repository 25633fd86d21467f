// PickCrew in lockstep (app/workflows/picking_run.h): the cell makes the trials the store holds
// and no more, and a cancel (the CLI's Ctrl-C, the GUI's Cancel) still writes the trial being
// made.
#include "app/workflows/picking_run.h"

#include <gtest/gtest.h>

#include <unistd.h>
#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

// Passes every call to the simulated cell. At each Capture it notes how many trials the store
// holds (read through a connection of its own); at Execute number `interrupt_at` it sets the
// run's cancel token, as an operator's Ctrl-C during that pick.
class WatchedCell final : public core::RobotCell {
 public:
  WatchedCell(std::unique_ptr<core::RobotCell> inner, const fs::path& store, int interrupt_at,
              std::atomic<bool>* cancel)
      : inner_(std::move(inner)), interrupt_at_(interrupt_at), cancel_(cancel) {
    auto opened = storage::Store::Open(store, storage::Store::Mode::kOpenExisting);
    if (!opened) throw std::runtime_error(opened.error());
    store_ = std::move(opened).value();
  }
  std::string name() const override { return inner_->name(); }
  const core::GripperModel& gripper() const override { return inner_->gripper(); }
  core::CellInfo Describe() const override { return inner_->Describe(); }
  core::Result<core::Unit> NewPile(uint64_t seed) override {
    ++piles;
    return inner_->NewPile(seed);
  }
  std::optional<std::vector<bool>> KnownPartsInBin() const override {
    return inner_->KnownPartsInBin();
  }
  std::optional<core::CaptureTruth> LastCaptureTruth() const override {
    return inner_->LastCaptureTruth();
  }
  core::Result<core::DepthImage> Capture() override {
    stored_at_capture.push_back(store_->TrialCount());
    return inner_->Capture();
  }
  core::Result<core::PickOutcome> Execute(const core::PickRequest& request) override {
    if (++executes == interrupt_at_) *cancel_ = true;
    return inner_->Execute(request);
  }

  int piles = 0, executes = 0;
  std::vector<int64_t> stored_at_capture;

 private:
  std::unique_ptr<core::RobotCell> inner_;
  std::unique_ptr<storage::Store> store_;
  int interrupt_at_;
  std::atomic<bool>* cancel_;
};

class PickCrewTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("binpick_pick_crew_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto opened = storage::Store::Open(dir_ / "a.db", storage::Store::Mode::kCreate);
    ASSERT_TRUE(opened) << opened.error();
    store_ = std::move(opened).value();
  }
  void TearDown() override {
    store_.reset();
    fs::remove_all(dir_);
  }
  // A one-worker crew on l_bracket piles whose cell is watched.
  WatchedCell* Watch(PickCrew& crew, int interrupt_at = 0) {
    auto watched = std::make_unique<WatchedCell>(std::move(crew.rig().cell), dir_ / "a.db",
                                                 interrupt_at, &cancel_);
    WatchedCell* w = watched.get();
    crew.rig().cell = std::move(watched);
    return w;
  }

  fs::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::atomic<bool> cancel_{false};
  RunControl control_{&cancel_, {}};
};

// Seed 35: trials 1 to 5 are picks of the first pile, trial 6 finds nothing to pick there and
// drops it, trial 7 is of the second pile.
TEST_F(PickCrewTest, InLockstepEachTrialBeginsOnceTheOneBeforeIsStoredAndNoneBeyondTheRun) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  EXPECT_FALSE(crew.lockstep());
  crew.set_lockstep(true);
  WatchedCell* cell = Watch(crew);
  crew.Begin(*store_, 35);
  const Tally t = crew.Run(PickMode{}, 7, RunCount::kTrials, control_);
  EXPECT_EQ(t.trials, 7);
  EXPECT_FALSE(t.interrupted);
  EXPECT_EQ(store_->TrialCount(), 7);
  EXPECT_EQ(cell->stored_at_capture, (std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(cell->executes, t.executed);
  EXPECT_EQ(cell->piles, 2);
  EXPECT_EQ(t.nothing, 1);
  // a second run goes on from where the first ended and again makes only what it stores
  const Tally u = crew.Run(PickMode{}, 2, RunCount::kTrials, control_);
  EXPECT_EQ(u.trials, 2);
  EXPECT_EQ(store_->TrialCount(), 9);
  EXPECT_EQ(cell->stored_at_capture.size(), 9u);
  EXPECT_EQ(cell->stored_at_capture.back(), 8);
  EXPECT_EQ(cell->executes, t.executed + u.executed);
}

TEST_F(PickCrewTest, InLockstepACancelDuringAPickWritesThatPickAndEndsTheRun) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  crew.set_lockstep(true);
  WatchedCell* cell = Watch(crew, /*interrupt_at=*/2);
  crew.Begin(*store_, 35);
  const Tally t = crew.Run(PickMode{}, 10, RunCount::kTrials, control_);
  EXPECT_TRUE(t.interrupted);
  EXPECT_EQ(cell->executes, 2);
  EXPECT_EQ(t.trials, 2);
  EXPECT_EQ(t.executed, 2);
  EXPECT_EQ(store_->TrialCount(), 2);  // the pick the cancel came during is stored
  EXPECT_EQ(cell->stored_at_capture, (std::vector<int64_t>{0, 1}));
}

}  // namespace
}  // namespace binpick::app
