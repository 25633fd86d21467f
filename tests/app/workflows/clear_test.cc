// Bins picked until they end (PickMode::clear): a failed grasp on a pile it left as it was is
// not chosen again, each of the bin's ends, and the same bins whatever the number of workers.
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "app/workflows/picking_run.h"
#include "core/bin_clearing.h"
#include "core/linear_svm.h"
#include "core/sim/simulated_cell.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

// Passes every call to the simulated cell, but a pick it executes fails and leaves the pile
// as it was: the fingers close on nothing and the outcome sensor reads an empty hand. With
// `one_part`, each new pile keeps only its first part.
class ScriptedCell final : public core::RobotCell {
 public:
  ScriptedCell(std::unique_ptr<core::RobotCell> inner, bool fail, bool one_part,
               std::atomic<bool>* cancel = nullptr, int cancel_at = 0)
      : inner_(std::move(inner)),
        fail_(fail),
        one_part_(one_part),
        cancel_(cancel),
        cancel_at_(cancel_at) {}
  std::string name() const override { return inner_->name(); }
  const core::GripperModel& gripper() const override { return inner_->gripper(); }
  core::CellInfo Describe() const override { return inner_->Describe(); }
  core::Result<core::Unit> NewPile(uint64_t seed) override {
    auto made = inner_->NewPile(seed);
    if (!made || !one_part_) return made;
    auto& sim = static_cast<sim::SimulatedCell&>(*inner_);
    return sim.SetPile({sim.PartPoses().front()}, seed, true);
  }
  std::optional<std::vector<bool>> KnownPartsInBin() const override {
    return inner_->KnownPartsInBin();
  }
  std::optional<core::CaptureTruth> LastCaptureTruth() const override {
    return inner_->LastCaptureTruth();
  }
  core::Result<core::DepthImage> Capture() override { return inner_->Capture(); }
  core::Result<core::PickOutcome> Execute(const core::PickRequest& request) override {
    if (cancel_ != nullptr && ++executes_ == cancel_at_) *cancel_ = true;
    if (!fail_) return inner_->Execute(request);
    core::PickOutcome o;
    o.result = core::PickResult::kMissed;
    o.readings.opening_after_lift = 0;
    o.final_opening = 0;
    core::PickPath path;  // down to the grasp and up again, in the simulated cell's times
    path.approach_W = request.grasp.X_WG.translation() + Eigen::Vector3d(0, 0, 0.1);
    path.lifted_W = request.grasp.X_WG.translation() + Eigen::Vector3d(0, 0, 0.15);
    path.carried_W = path.lifted_W;
    path.approach = 1.0;
    path.close = 0.65;
    path.lift = 0.6;
    path.carry = 1.0;
    o.path = path;
    return core::Result<core::PickOutcome>::Ok(o);
  }

 private:
  std::unique_ptr<core::RobotCell> inner_;
  bool fail_, one_part_;
  std::atomic<bool>* cancel_;
  int cancel_at_, executes_ = 0;
};

class ClearTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("binpick_clear_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    store_ = OpenNew("a.db");
  }
  void TearDown() override {
    store_.reset();
    fs::remove_all(dir_);
  }
  std::unique_ptr<storage::Store> OpenNew(const std::string& name) {
    auto opened = storage::Store::Open(dir_ / name, storage::Store::Mode::kCreate);
    EXPECT_TRUE(opened) << opened.error();
    return std::move(opened).value();
  }
  void Script(PickCrew& crew, bool fail, bool one_part, int cancel_at = 0) {
    crew.rig().cell = std::make_unique<ScriptedCell>(std::move(crew.rig().cell), fail, one_part,
                                                     &cancel_, cancel_at);
  }
  static PickMode Clear() {
    PickMode mode;
    mode.clear = true;
    return mode;
  }

  fs::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::atomic<bool> cancel_{false};
  RunControl control_{&cancel_, {}};
};

TEST_F(ClearTest, AGraspThatFailedOnAnUnchangedPileIsNotChosenAgain) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  Script(crew, /*fail=*/true, /*one_part=*/false);
  crew.Begin(*store_, 35);
  const Tally t = crew.Run(Clear(), 1, RunCount::kBins, control_);
  ASSERT_EQ(t.bins.size(), 1u);
  const storage::BinRecord& bin = t.bins.front();
  // every pick fails and nothing moves: the pile keeps its parts to the end
  EXPECT_NE(bin.end, core::BinEnd::kEmpty);
  EXPECT_NE(bin.end, core::BinEnd::kInterrupted);
  EXPECT_LE(bin.trials, PickTrialRunner::kPicksPerPartLimit * 9);
  EXPECT_GE(bin.picks, 2);
  EXPECT_EQ(bin.successes, 0);
  EXPECT_EQ(bin.parts_left, bin.parts);
  EXPECT_GT(bin.cell_seconds, 0);
  // the bin row as stored, and its trials in order
  const std::vector<storage::BinRecord> stored = store_->Bins();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].end, bin.end);
  EXPECT_EQ(stored[0].exclusions, bin.exclusions);
  const std::vector<int64_t> ids = store_->BinTrials(bin.id);
  ASSERT_EQ(static_cast<int>(ids.size()), bin.trials);
  std::vector<core::Grasp> tried;
  bool last_executed = false;
  for (size_t k = 0; k < ids.size(); ++k) {
    const auto trial = store_->LoadTrial(ids[k]);
    ASSERT_TRUE(trial);
    EXPECT_EQ(trial->bin_id, bin.id);
    EXPECT_EQ(trial->pile_pick, static_cast<int>(k));
    last_executed = trial->executed_grasp.has_value();
    if (!last_executed) {  // the bin's last: nothing left to choose
      EXPECT_EQ(k + 1, ids.size());
      break;
    }
    // no grasp near one tried before: the pile is as it was after each of them
    EXPECT_FALSE(core::NearAnyGrasp(*trial->executed_grasp, tried)) << "trial " << k;
    const auto excluded = std::count_if(
        trial->candidates.begin(), trial->candidates.end(),
        [](const storage::CandidateRecord& c) { return c.fate == core::CandidateFate::kExcluded; });
    if (k > 0) {
      EXPECT_GT(excluded, 0) << "trial " << k;
    } else {
      EXPECT_EQ(excluded, 0);
    }
    tried.push_back(*trial->executed_grasp);
  }
  // each failure judged by a later capture of the unchanged pile was excluded
  EXPECT_EQ(bin.exclusions, last_executed ? bin.picks - 1 : bin.picks);
}

TEST_F(ClearTest, ABinWhoseEveryCandidateIsExcludedNeedsAPerson) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  Script(crew, /*fail=*/true, /*one_part=*/false);
  crew.Begin(*store_, 35);
  PickMode mode = Clear();
  mode.near = {1.0, 4.0};  // one failure excludes every grasp of the pile
  const Tally t = crew.Run(mode, 1, RunCount::kBins, control_);
  ASSERT_EQ(t.bins.size(), 1u);
  EXPECT_EQ(t.bins[0].end, core::BinEnd::kNeedsPerson);
  EXPECT_EQ(t.bins[0].trials, 2);
  EXPECT_EQ(t.bins[0].picks, 1);
  EXPECT_EQ(t.bins[0].exclusions, 1);
  EXPECT_EQ(t.bins[0].parts_left, 9);
  EXPECT_GT(*t.bins[0].parts_visible, 0);
}

TEST_F(ClearTest, ABinOfOnePartPickedOutIsEmpty) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  Script(crew, /*fail=*/false, /*one_part=*/true);
  crew.Begin(*store_, 3);
  const Tally t = crew.Run(Clear(), 1, RunCount::kBins, control_);
  ASSERT_EQ(t.bins.size(), 1u);
  EXPECT_EQ(t.bins[0].end, core::BinEnd::kEmpty);
  EXPECT_EQ(t.bins[0].parts, 1);
  EXPECT_EQ(t.bins[0].parts_left, 0);
  EXPECT_EQ(t.bins[0].parts_visible, 0);
  EXPECT_EQ(t.bins[0].successes, 1);
  EXPECT_EQ(t.bins[0].picks, t.bins[0].trials);
}

TEST_F(ClearTest, WithAModelThatPredictsNoSuccessNothingIsPickable) {
  // Σh and Σd weigh nothing and the bias is below the hyperplane: every candidate fails
  const core::LinearSvm never(store_->layout(), {}, Eigen::VectorXd::Zero(2),
                              Eigen::VectorXd::Ones(2), Eigen::VectorXd::Zero(2), -1.0);
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  crew.Begin(*store_, 35);
  PickMode mode = Clear();
  mode.training = false;
  mode.discriminator = &never;
  mode.stop_on_predicted_failure = true;
  const Tally t = crew.Run(mode, 1, RunCount::kBins, control_);
  ASSERT_EQ(t.bins.size(), 1u);
  EXPECT_EQ(t.bins[0].end, core::BinEnd::kNothingPickable);
  EXPECT_EQ(t.bins[0].trials, 1);
  EXPECT_EQ(t.bins[0].picks, 0);
  EXPECT_EQ(t.skipped, 1);
}

TEST_F(ClearTest, ARunEndedWithinABinMarksItInterrupted) {
  PickCrew crew("l_bracket", Perception::kCloud, 1);
  crew.set_lockstep(true);
  Script(crew, /*fail=*/true, /*one_part=*/false, /*cancel_at=*/2);
  crew.Begin(*store_, 35);
  const Tally t = crew.Run(Clear(), 3, RunCount::kBins, control_);
  EXPECT_TRUE(t.interrupted);
  ASSERT_EQ(t.bins.size(), 1u);
  EXPECT_EQ(t.bins[0].end, core::BinEnd::kInterrupted);
  EXPECT_EQ(t.bins[0].trials, 2);
  EXPECT_EQ(store_->Bins().at(0).end, core::BinEnd::kInterrupted);
  EXPECT_EQ(store_->TrialCount(), 2);
}

TEST_F(ClearTest, TheSameSeedGivesTheSameBinsWhateverTheWorkers) {
  std::vector<std::vector<storage::BinRecord>> runs;
  for (const int workers : {1, 2}) {
    auto store = OpenNew("w" + std::to_string(workers) + ".db");
    PickCrew crew("l_bracket", Perception::kCloud, workers);
    crew.Begin(*store, 11);
    // with incremental perception, which keeps each bin's last frame and poses
    PickMode mode = Clear();
    mode.incremental = true;
    const Tally t = crew.Run(mode, 2, RunCount::kBins, control_);
    ASSERT_EQ(t.bins.size(), 2u);
    runs.push_back(store->Bins());
    // and the trials, pick by pick
    if (workers == 2) {
      auto opened = storage::Store::Open(dir_ / "w1.db", storage::Store::Mode::kOpenExisting);
      ASSERT_TRUE(opened);
      const std::unique_ptr<storage::Store> one = std::move(opened).value();
      ASSERT_EQ(one->TrialCount(), store->TrialCount());
      for (int64_t id = 1; id <= store->TrialCount(); ++id) {
        const auto a = one->LoadTrial(id);
        const auto b = store->LoadTrial(id);
        ASSERT_TRUE(a && b);
        EXPECT_EQ(a->bin_id, b->bin_id);
        EXPECT_EQ(a->pile_pick, b->pile_pick);
        EXPECT_NE(a->source_detail.find("incremental"), std::string::npos) << a->source_detail;
        EXPECT_EQ(a->outcome, b->outcome);
        ASSERT_EQ(a->executed_grasp.has_value(), b->executed_grasp.has_value());
        if (a->executed_grasp) {
          EXPECT_TRUE(a->executed_grasp->X_WG.isApprox(b->executed_grasp->X_WG, 0));
        }
      }
    }
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].pile_seed, runs[1][i].pile_seed);
    EXPECT_EQ(runs[0][i].end, runs[1][i].end);
    EXPECT_EQ(runs[0][i].trials, runs[1][i].trials);
    EXPECT_EQ(runs[0][i].successes, runs[1][i].successes);
    EXPECT_EQ(runs[0][i].parts_left, runs[1][i].parts_left);
    EXPECT_EQ(runs[0][i].exclusions, runs[1][i].exclusions);
  }
}

}  // namespace
}  // namespace binpick::app
