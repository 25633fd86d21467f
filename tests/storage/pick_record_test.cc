// The store's record of why a pick ended as it did (schema 4): the cell's result kind, the
// first cause, the target's push, slip and loss, each contact's force and move; older stores
// upgraded in place; the exact executed grasp.
#include <sqlite3.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "storage/store.h"
#include "tests/test_dir.h"
#include "tests/test_postgres.h"

namespace binpick::storage {
namespace {

namespace fs = std::filesystem;

class PickRecordTest : public ::testing::Test {
 protected:
  std::unique_ptr<Store> Open(const fs::path& path, Store::Mode mode) {
    auto s = Store::Open(path, mode);
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return std::move(s).value();
  }
  binpick::testing::TestDir test_dir_{"binpick_pickrecord_"};
  const fs::path& dir_ = test_dir_.path();
};

// the same records on both back ends: a store file, or a fresh PostgreSQL database
class AnyPickRecordTest : public PickRecordTest, public ::testing::WithParamInterface<bool> {
 protected:
  std::unique_ptr<Store> CreateStore() {
    if (!GetParam()) return Open(dir_ / "s.db", Store::Mode::kCreate);
    database_.emplace();
    return Open(database_->url(), Store::Mode::kCreate);
  }
  std::optional<binpick::testing::TestDatabase> database_;
};
INSTANTIATE_TEST_SUITE_P(BackEnds, AnyPickRecordTest, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& p) {
                           return p.param ? "Postgres" : "Sqlite";
                         });

// an executed simulated trial with one pose (0.5 mm off), its chosen candidate and two contacts
TrialRecord ExecutedTrial(bool success) {
  TrialRecord t;
  t.source = TrialSource::kSimulated;
  t.status = TrialStatus::kExecuted;
  PartPoseRecord pose;
  pose.X_WO.translation() = Eigen::Vector3d(0.0105, 0, 0.02);
  pose.X_WO_true = core::Pose(Eigen::Translation3d(0.01, 0, 0.02));
  t.poses = {pose, pose};
  CandidateRecord c;
  c.object = 1;
  c.fate = core::CandidateFate::kChosen;
  t.candidates = {c};
  t.chosen_candidate = 0;
  core::Grasp g;
  // a turn whose quaternion does not give back the same matrix bit for bit
  g.X_WG.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1, 0.2).normalized()).toRotationMatrix();
  g.X_WG.translation() = Eigen::Vector3d(0.1 / 3, -0.2 / 7, 0.1);
  g.preshape_opening = 0.08;
  g.grasp_opening = 0.03;
  t.executed_grasp = g;
  t.outcome = success ? Outcome::kSuccess : Outcome::kFailure;
  t.label = LabelOf(t.outcome);
  ContactRecord a;
  a.finger = 1;
  a.part_index = 0;
  a.phase = "approach";
  a.time = 0.125;
  a.peak_force = 12.5;
  a.part_moved = 0.004;
  a.cell_part = 6;
  ContactRecord b = a;
  b.finger = 0;
  b.part_index = -1;
  b.phase = "closing";
  b.peak_force.reset();
  b.part_moved.reset();
  b.cell_part.reset();
  t.contacts = {a, b};
  t.pick.result = success ? core::PickResult::kSuccess : core::PickResult::kDropped;
  t.pick.cause = success ? core::PickCause::kNone : core::PickCause::kSlipped;
  t.pick.cause_text = success ? "success" : "dropped during lift after slipping 9.0 mm";
  t.pick.target_push = 0.0012;
  t.pick.lost_phase = success ? std::nullopt : std::optional(core::PickPhase::kLift);
  t.pick.lost_slip = success ? std::nullopt : std::optional(0.009);
  t.pick.slip = success ? std::optional(0.001) : std::nullopt;
  t.pick.held_part = -1;
  t.pick.target_part = 3;
  t.pick.cell_digest = std::string(64, 'a');
  return t;
}

TEST_P(AnyPickRecordTest, APickRecordAndItsContactsComeBackAsWritten) {
  auto store = CreateStore();
  const TrialRecord written = ExecutedTrial(false);
  const int64_t id = store->AddTrial(written);
  const auto t = store->LoadTrial(id, false);
  ASSERT_TRUE(t);
  const PickRecord& p = t->pick;
  EXPECT_EQ(p.result, core::PickResult::kDropped);
  EXPECT_EQ(p.cause, core::PickCause::kSlipped);
  EXPECT_EQ(p.cause_text, written.pick.cause_text);
  EXPECT_EQ(p.target_push, 0.0012);
  EXPECT_EQ(p.lost_phase, core::PickPhase::kLift);
  EXPECT_EQ(p.lost_slip, 0.009);
  EXPECT_FALSE(p.slip);
  EXPECT_EQ(p.held_part, -1);
  EXPECT_EQ(p.target_part, 3);
  EXPECT_EQ(p.cell_digest, written.pick.cell_digest);
  ASSERT_EQ(t->contacts.size(), 2u);
  EXPECT_EQ(t->contacts[0].peak_force, 12.5);
  EXPECT_EQ(t->contacts[0].part_moved, 0.004);
  EXPECT_EQ(t->contacts[0].cell_part, 6);
  EXPECT_EQ(t->contacts[1].finger, 0);  // the palm
  EXPECT_FALSE(t->contacts[1].peak_force);
  EXPECT_FALSE(t->contacts[1].cell_part);
  // the executed grasp comes back bit for bit, not through its quaternion
  ASSERT_TRUE(t->executed_grasp);
  EXPECT_EQ(t->executed_grasp->X_WG.matrix(), written.executed_grasp->X_WG.matrix());
  const Eigen::Quaterniond q(written.executed_grasp->X_WG.linear());
  EXPECT_NE(q.normalized().toRotationMatrix(), written.executed_grasp->X_WG.linear())
      << "the fixture's turn should not survive a quaternion round trip exactly";
}

TEST_P(AnyPickRecordTest, TheArmsForceAndStopComeBackAndAStopNeedsABlockedResult) {
  auto store = CreateStore();
  TrialRecord t = ExecutedTrial(false);
  t.pick.result = core::PickResult::kBlocked;
  t.pick.cause = core::PickCause::kBlocked;
  t.pick.cause_text = "the arm stopped on 52.4 N during approach";
  t.pick.lost_phase.reset();
  t.pick.lost_slip.reset();
  t.pick.hand_force = 52.4;
  t.pick.stop_phase = core::PickPhase::kApproach;
  t.pick.approach_shortfall = 0.0071;
  const int64_t id = store->AddTrial(t);
  const auto back = store->LoadTrial(id, false);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->pick.result, core::PickResult::kBlocked);
  EXPECT_EQ(back->pick.cause, core::PickCause::kBlocked);
  EXPECT_EQ(back->pick.hand_force, 52.4);
  EXPECT_EQ(back->pick.stop_phase, core::PickPhase::kApproach);
  EXPECT_EQ(back->pick.approach_shortfall, 0.0071);
  TrialFilter f;
  f.result = core::PickResult::kBlocked;
  EXPECT_EQ(store->ListTrials(f).size(), 1u);
  // a stop on a pick that is not blocked, or a negative force, is refused and nothing written
  TrialRecord bad = ExecutedTrial(false);
  bad.pick.stop_phase = core::PickPhase::kLift;
  EXPECT_THROW((void)store->AddTrial(bad), std::invalid_argument);
  bad = ExecutedTrial(false);
  bad.pick.hand_force = -1;
  EXPECT_THROW((void)store->AddTrial(bad), std::invalid_argument);
  EXPECT_EQ(store->ListTrials({}).size(), 1u);
}

TEST_P(AnyPickRecordTest, ListingsFilterByResultAndCauseAndPicksCarryTheTargetsPose) {
  auto store = CreateStore();
  const int64_t failed = store->AddTrial(ExecutedTrial(false));
  const int64_t worked = store->AddTrial(ExecutedTrial(true));
  TrialRecord nothing;
  nothing.source = TrialSource::kSimulated;
  nothing.status = TrialStatus::kNothingToPick;
  const int64_t none = store->AddTrial(nothing);
  TrialFilter f;
  f.result = core::PickResult::kDropped;
  auto rows = store->ListTrials(f);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].id, failed);
  EXPECT_EQ(rows[0].cause, core::PickCause::kSlipped);
  f = {};
  f.cause = core::PickCause::kNone;
  rows = store->ListTrials(f);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].id, worked);
  rows = store->ListTrials();
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_FALSE(rows[2].result);  // not executed: no result
  const auto picks = store->ListPicks();
  ASSERT_EQ(picks.size(), 2u);  // executed only
  EXPECT_EQ(picks[0].id, failed);
  ASSERT_TRUE(picks[0].X_WO && picks[0].X_WO_true);  // the chosen candidate's pose (pose 1)
  EXPECT_NEAR((picks[0].X_WO->translation() - picks[0].X_WO_true->translation()).norm(), 0.0005,
              1e-12);
  EXPECT_EQ(store->PileTrials(5).size(), 0u);
  EXPECT_EQ(store->TrialsWithStatus(TrialStatus::kNothingToPick), std::vector<int64_t>{none});
  EXPECT_EQ(store->TrialsWithStatus(TrialStatus::kExecuted),
            (std::vector<int64_t>{failed, worked}));
  EXPECT_TRUE(store->TrialsWithStatus(TrialStatus::kSkipped).empty());
}

TEST_P(AnyPickRecordTest, AnExecutedTrialWithoutAResultIsUnknownUnlessItSucceeded) {
  auto store = CreateStore();
  TrialRecord t = ExecutedTrial(false);
  t.pick = {};
  const int64_t failed = store->AddTrial(t);
  t.outcome = Outcome::kSuccess;
  const int64_t worked = store->AddTrial(t);
  EXPECT_FALSE(store->LoadTrial(failed, false)->pick.result);
  EXPECT_EQ(store->LoadTrial(failed, false)->pick.cause, core::PickCause::kUnknown);
  EXPECT_EQ(store->LoadTrial(failed, false)->pick.cause_text, "the cell reported no result");
  EXPECT_EQ(store->LoadTrial(worked, false)->pick.result, core::PickResult::kSuccess);
  EXPECT_EQ(store->LoadTrial(worked, false)->pick.cause, core::PickCause::kNone);
}

TEST_P(AnyPickRecordTest, InconsistentPickRecordsAreRefusedAndNothingIsWritten) {
  auto store = CreateStore();
  TrialRecord t = ExecutedTrial(false);
  t.pick.result = core::PickResult::kSuccess;  // but the outcome is failure
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  t = ExecutedTrial(false);
  t.status = TrialStatus::kSkipped;  // a result of a pick never made
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  t = ExecutedTrial(false);
  t.contacts[0].part_index = -2;
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  t = ExecutedTrial(false);
  t.pick.held_part = -3;
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  EXPECT_EQ(store->TrialCount(), 0);
}

// tests/data/store-v3.db: written by binpick at schema 3 (`binpick collect --trials 3 --seed 5
// --fresh-pile`): two executed failures, one trial that found nothing to pick
TEST_F(PickRecordTest, AStoreWrittenAtSchemaThreeUpgradesInPlaceWithNothingLost) {
  const fs::path path = dir_ / "old.db";
  fs::copy_file(fs::path(BINPICK_TEST_DATA_DIR) / "store-v3.db", path);
  int contacts_before = 0;
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(
        db,
        "SELECT (SELECT count(*) FROM contacts), (SELECT user_version FROM pragma_user_version)",
        -1, &s, nullptr);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    contacts_before = sqlite3_column_int(s, 0);
    EXPECT_EQ(sqlite3_column_int(s, 1), 3);
    sqlite3_finalize(s);
    sqlite3_close(db);
  }
  ASSERT_GT(contacts_before, 0);
  auto store = Open(path, Store::Mode::kOpenExisting);
  EXPECT_TRUE(store->CheckIntegrity()) << store->CheckIntegrity().error();
  ASSERT_EQ(store->TrialCount(), 3);
  int contacts = 0;
  for (int64_t id = 1; id <= 3; ++id) {
    const auto t = store->LoadTrial(id);
    ASSERT_TRUE(t);
    ASSERT_TRUE(t->depth);  // sensor data intact
    contacts += static_cast<int>(t->contacts.size());
    if (t->status == TrialStatus::kExecuted) {
      EXPECT_EQ(t->outcome, Outcome::kFailure);
      EXPECT_FALSE(t->pick.result);  // a schema-3 failure's kind was never stored
      EXPECT_EQ(t->pick.cause, core::PickCause::kUnknown);
      EXPECT_EQ(t->pick.cause_text, "recorded before the store kept causes");
      EXPECT_TRUE(t->pick.cell_digest.empty());
      EXPECT_FALSE(t->contacts.empty());
      EXPECT_FALSE(t->contacts[0].peak_force);
      EXPECT_EQ(store->History(id).size(), 1u);
      // schema 10: a simulated trial of before was labelled by the simulator's judgement
      EXPECT_EQ(t->true_outcome, Outcome::kFailure);
      EXPECT_EQ(t->sensed.sensor, core::OutcomeSensor::kTruth);
      EXPECT_FALSE(t->sensed.readings.opening_after_lift);
      EXPECT_FALSE(t->sensed.margin);
    } else {
      EXPECT_FALSE(t->pick.result);
      EXPECT_FALSE(t->true_outcome);
      EXPECT_FALSE(t->sensed.sensor);
    }
  }
  EXPECT_EQ(contacts, contacts_before);
  TrialFilter f;
  f.cause = core::PickCause::kUnknown;
  EXPECT_EQ(store->ListTrials(f).size(), 2u);
  EXPECT_EQ(store->TrueOutcomes().size(), 2u);
  // the upgraded store takes new trials with their causes, and sensed labels with their readings
  TrialRecord sensed = ExecutedTrial(false);
  sensed.true_outcome = Outcome::kFailure;
  sensed.outcome = Outcome::kSuccess;  // a drop after the width check
  sensed.label = Label::kSuccess;
  sensed.sensed = {core::OutcomeSensor::kWidth, {0.0291, std::nullopt}, 50.2};
  const int64_t id = store->AddTrial(sensed);
  const auto back = store->LoadTrial(id, false);
  EXPECT_EQ(back->pick.cause, core::PickCause::kSlipped);
  EXPECT_EQ(back->outcome, Outcome::kSuccess);
  EXPECT_EQ(back->true_outcome, Outcome::kFailure);
  EXPECT_EQ(back->label, Label::kSuccess);
  EXPECT_EQ(back->sensed.sensor, core::OutcomeSensor::kWidth);
  EXPECT_EQ(back->sensed.readings.opening_after_lift, 0.0291);
  EXPECT_FALSE(back->sensed.readings.held_mass);
  EXPECT_EQ(back->sensed.margin, 50.2);
  EXPECT_EQ(store->TrueOutcomes().at(id), Outcome::kFailure);
  // breakdowns are of what happened: the simulator's judgement
  EXPECT_EQ(store->ListPicks().back().outcome, Outcome::kFailure);
  EXPECT_EQ(store->ListPicks().back().reported, Outcome::kSuccess);
  // a result that contradicts the judgement is refused
  TrialRecord contradicts = sensed;
  contradicts.true_outcome = Outcome::kSuccess;
  EXPECT_THROW(store->AddTrial(contradicts), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::storage
