// The GUI's state and actions without pixels (relabel, undo, redo, filter, order, review
// queue, scripts), then the headless window against a golden image and the real window under
// Xvfb. The store is analytic: twelve trials whose features, outcomes and clouds are set here.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <imgui.h>
#include <nlohmann/json.hpp>

#include "app/cell_rpc/cell_server.h"
#include "app/cli/commands.h"
#include "app/gui/internal.h"
#include "app/gui/view.h"
#include "app/gui/workbench.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "render/headless_ui.h"
#include "render/image.h"
#include "tests/golden.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using namespace binpick;
using app::RowFilter;
using app::RowOrder;
using app::TrialRow;
using app::Workbench;
using storage::Label;
using storage::Outcome;

// Trial k (1-based id k+1-1): successes have small sums, failures large ones, so both models
// learn the split; trial 4 is labelled against its outcome (failure observed, success label).
std::vector<storage::TrialRecord> AnalyticTrials() {
  std::vector<storage::TrialRecord> out;
  for (int k = 0; k < 12; ++k) {
    storage::TrialRecord t;
    t.created_at =
        "2026-01-02T03:04:" + std::string(k < 10 ? "0" : "") + std::to_string(k) + ".000Z";
    t.source = k % 3 == 0 ? storage::TrialSource::kImported : storage::TrialSource::kSimulated;
    const bool success = k % 2 == 0;
    t.outcome = success ? Outcome::kSuccess : Outcome::kFailure;
    t.label = k == 3 ? Label::kSuccess : storage::LabelOf(t.outcome);
    core::SweptVolumeFeatures f;
    f.histogram.assign(25, 0);
    f.n = success ? 2 + k : 40 + 3 * k;
    f.histogram[success ? 0 : 12] = f.n;
    f.sum_h = 0.002 * f.n;
    f.sum_d = 0.001 * f.n;
    t.features = f;
    core::Pose X_WG = core::Pose::Identity();
    X_WG.linear() =
        Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    X_WG.translation() = Eigen::Vector3d(0.01 * k, 0, 0.145);
    storage::CandidateRecord c;
    c.grasp_W = {X_WG, 0.06, 0.03};
    c.fate = core::CandidateFate::kChosen;
    c.features = f;
    t.candidates.push_back(c);
    t.poses.push_back({});
    t.chosen_candidate = 0;
    t.executed_grasp = c.grasp_W;
    if (!success) {
      // the failures' results and first causes: dropped (slipped) for ids 4 and 8, missed
      // for ids 2, 6 and 10 (no hold; a neighbour while closing for 6), wrong part for 12
      const int id = k + 1;
      t.pick.result = id == 12      ? core::PickResult::kWrongPart
                      : id % 4 == 0 ? core::PickResult::kDropped
                                    : core::PickResult::kMissed;
      t.pick.cause = id == 12      ? core::PickCause::kOtherPart
                     : id % 4 == 0 ? core::PickCause::kSlipped
                     : id == 6     ? core::PickCause::kNeighbourOnClosing
                                   : core::PickCause::kNoHold;
      t.pick.cause_text = std::string(core::PickCauseName(t.pick.cause));
    }
    for (int i = -12; i <= 12; ++i)
      for (int j = -12; j <= 12; ++j) t.cloud.emplace_back(0.01f * i, 0.01f * j, 0.f);
    for (int i = 0; i < 6; ++i)
      t.cloud.push_back((X_WG * Eigen::Vector3d(0.002 * i, 0.03, 0.12)).cast<float>());
    out.push_back(t);
  }
  return out;
}

class WorkbenchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (dir_.path() / "s.db").string();
    auto s = storage::Store::Open(path_, storage::Store::Mode::kCreate);
    ASSERT_TRUE(s) << s.error();
    s.value()->AddTrials(AnalyticTrials());
    app::TrainingParams params;
    params.forest.num_trees = 20;
    app::TrainIntoStore(*s.value(), core::ModelKind::kLinearSvm, params, 0);
    app::TrainIntoStore(*s.value(), core::ModelKind::kRandomForest, params, 0);
    wb_ = std::make_unique<Workbench>(std::move(s).value(), "tester");
  }
  // The label as another process would read it now.
  Label StoredLabel(int64_t id) {
    auto other = storage::Store::Open(path_, storage::Store::Mode::kOpenExisting);
    return other.value()->LoadTrial(id, false)->label;
  }
  binpick::testing::TestDir dir_{"binpick_workbench_"};
  std::string path_;
  std::unique_ptr<Workbench> wb_;
};

TEST_F(WorkbenchTest, ATrialIsDrawnInTheBinOfTheCellItWasMadeOn) {
  storage::Store& store = wb_->store();
  core::CellInfo cell;
  cell.name = "hironx@lab";
  cell.part = "l_bracket";
  cell.bin.inner_x = 0.30;  // wider than the simulated cell's 0.17 m
  storage::TrialRecord on_cell;
  on_cell.source = storage::TrialSource::kReal;
  on_cell.cell_id = store.AddCell(cell);
  storage::TrialRecord unknown_cell;
  unknown_cell.source = storage::TrialSource::kReal;
  storage::TrialRecord old_simulated;
  old_simulated.source = storage::TrialSource::kSimulated;
  app::TrialAssetCache assets(store);
  const auto drawn = assets.For(*store.LoadTrial(store.AddTrial(on_cell), false));
  ASSERT_EQ(drawn.bin.size(), 5u);
  EXPECT_DOUBLE_EQ(drawn.bin[0].hi.x(), 0.16);  // the floor reaches the stored cell's walls
  EXPECT_TRUE(assets.For(*store.LoadTrial(store.AddTrial(unknown_cell), false)).bin.empty());
  const auto sim = assets.For(*store.LoadTrial(store.AddTrial(old_simulated), false));
  ASSERT_EQ(sim.bin.size(), 5u);
  EXPECT_DOUBLE_EQ(sim.bin[0].hi.x(), 0.095);  // the default simulated cell's
}

TEST_F(WorkbenchTest, LoadsEveryTrialWithBothModelsPredictions) {
  ASSERT_EQ(wb_->rows().size(), 12u);
  EXPECT_EQ(wb_->visible().size(), 12u);
  ASSERT_TRUE(wb_->newest_svm());
  ASSERT_TRUE(wb_->newest_rf());
  for (const auto& r : wb_->rows()) {
    ASSERT_TRUE(r.svm) << r.id;
    ASSERT_TRUE(r.rf) << r.id;
  }
  // the analytic split is learnt: trial 1 (a small-sum success) is predicted success by both
  EXPECT_TRUE(wb_->Row(1)->svm->success);
  EXPECT_TRUE(wb_->Row(1)->rf->success);
  EXPECT_FALSE(wb_->Row(2)->rf->success);
}

TEST_F(WorkbenchTest, RelabelIsStoredAtOnceAndUndoRedoWorkAcrossTrials) {
  EXPECT_FALSE(wb_->Relabel(Label::kFailure));  // nothing selected
  ASSERT_TRUE(wb_->Select(3));
  ASSERT_TRUE(wb_->Relabel(Label::kFailure, "slipped on the video"));
  EXPECT_EQ(StoredLabel(3), Label::kFailure);  // written, not buffered
  ASSERT_TRUE(wb_->Select(5));
  ASSERT_TRUE(wb_->Relabel(Label::kUnlabelled));
  EXPECT_EQ(wb_->Row(5)->label, Label::kUnlabelled);
  // undo goes back through the session's changes, newest first, selecting each trial
  ASSERT_TRUE(wb_->Undo());
  EXPECT_EQ(*wb_->selected(), 5);
  EXPECT_EQ(StoredLabel(5), Label::kSuccess);
  ASSERT_TRUE(wb_->Undo());
  EXPECT_EQ(*wb_->selected(), 3);
  EXPECT_EQ(StoredLabel(3), Label::kSuccess);
  EXPECT_FALSE(wb_->Undo());
  ASSERT_TRUE(wb_->Redo());
  EXPECT_EQ(StoredLabel(3), Label::kFailure);
  EXPECT_TRUE(wb_->CanRedo());
  // a new change drops what was left to redo
  ASSERT_TRUE(wb_->Select(7));
  ASSERT_TRUE(wb_->Relabel(Label::kSuccess));
  EXPECT_FALSE(wb_->CanRedo());
  EXPECT_FALSE(wb_->Redo());
  // the history has the reason and the user
  const auto h = wb_->store().History(3);
  ASSERT_GE(h.size(), 2u);
  EXPECT_EQ(h[1].reason, "slipped on the video");
  EXPECT_EQ(h[1].changed_by, "tester");
}

TEST_F(WorkbenchTest, ARelabelOverAnotherWindowsChangeIsAConflictAndShowsTheirLabel) {
  ASSERT_TRUE(wb_->Select(4));
  ASSERT_NE(wb_->SelectedTrial(), nullptr);  // the panel shows the trial at its version
  {
    auto other = storage::Store::Open(path_, storage::Store::Mode::kOpenExisting);
    ASSERT_TRUE(other.value()->Relabel(4, Label::kUnlabelled, "another window", ""));
  }
  const auto r = wb_->Relabel(Label::kSuccess);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("conflict"), std::string::npos) << r.error();
  EXPECT_EQ(StoredLabel(4), Label::kUnlabelled);      // their change stands
  EXPECT_EQ(wb_->Row(4)->label, Label::kUnlabelled);  // and this window shows it
  EXPECT_FALSE(wb_->CanUndo());
  // now shown, the same relabel goes through
  ASSERT_TRUE(wb_->Relabel(Label::kSuccess));
  EXPECT_EQ(StoredLabel(4), Label::kSuccess);
}

TEST_F(WorkbenchTest, FilterOrderAndNavigation) {
  RowFilter f;
  f.label = Label::kFailure;
  wb_->SetFilter(f);
  EXPECT_EQ(wb_->visible().size(), 5u);  // six failures, one of them labelled success
  for (size_t i : wb_->visible()) EXPECT_EQ(wb_->rows()[i].label, Label::kFailure);
  f = {};
  f.outcome = Outcome::kSuccess;
  f.source = storage::TrialSource::kSimulated;
  wb_->SetFilter(f);
  for (size_t i : wb_->visible()) {
    EXPECT_EQ(wb_->rows()[i].outcome, Outcome::kSuccess);
    EXPECT_EQ(wb_->rows()[i].source, storage::TrialSource::kSimulated);
  }
  f = {};
  f.predicted_success = false;
  wb_->SetFilter(f);
  for (size_t i : wb_->visible()) EXPECT_FALSE(wb_->rows()[i].rf->success);
  // navigation walks the filtered list and stops at its ends
  wb_->SetFilter({});
  wb_->SetOrder(RowOrder::kIdDescending);
  ASSERT_TRUE(wb_->Next());
  EXPECT_EQ(*wb_->selected(), 12);
  ASSERT_TRUE(wb_->Next());
  EXPECT_EQ(*wb_->selected(), 11);
  ASSERT_TRUE(wb_->Previous());
  EXPECT_EQ(*wb_->selected(), 12);
  EXPECT_FALSE(wb_->Previous());
  EXPECT_FALSE(wb_->Select(99));
  EXPECT_EQ(*wb_->selected(), 12);
}

// The browser groups a store's bins: by bin, each bin's picks in the order they were made;
// one bin alone; the selected trial's bin and pick.
TEST_F(WorkbenchTest, TheBrowserStepsThroughABinsPicksInOrder) {
  {
    auto s = storage::Store::Open(path_, storage::Store::Mode::kOpenExisting);
    ASSERT_TRUE(s) << s.error();
    storage::Store& store = *s.value();
    storage::BinRecord b;
    b.parts = 9;
    const int64_t first = store.AddBin(b);
    const int64_t second = store.AddBin(b);
    // trials 13 … 17 picked alternately from the two bins: 13 and 15 of the first, in the
    // order 15 then 13; 14, 16, 17 of the second
    const std::vector<std::pair<int64_t, int>> picks = {
        {first, 1}, {second, 0}, {first, 0}, {second, 1}, {second, 2}};
    for (const auto& [bin, pick] : picks) {
      storage::TrialRecord t = AnalyticTrials().front();
      t.bin_id = bin;
      t.pile_pick = pick;
      store.AddTrial(t);
    }
    b.id = first;
    b.trials = 2;
    b.end = core::BinEnd::kEmpty;
    store.UpdateBin(b);
  }
  wb_->Reload();
  ASSERT_EQ(wb_->bins().size(), 2u);
  wb_->SetOrder(RowOrder::kBin);
  std::vector<int64_t> order;
  for (const size_t i : wb_->visible()) order.push_back(wb_->rows()[i].id);
  ASSERT_EQ(order.size(), 17u);
  EXPECT_EQ(std::vector<int64_t>(order.begin(), order.begin() + 6),
            (std::vector<int64_t>{15, 13, 14, 16, 17, 1}));
  RowFilter f;
  f.bin = 2;
  wb_->SetFilter(f);
  ASSERT_TRUE(wb_->Next());
  EXPECT_EQ(*wb_->selected(), 14);
  ASSERT_TRUE(wb_->Next());
  EXPECT_EQ(*wb_->selected(), 16);
  ASSERT_TRUE(wb_->Next());
  EXPECT_EQ(*wb_->selected(), 17);
  EXPECT_FALSE(wb_->Next());
  const TrialRow* row = wb_->Row(17);
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->bin, 2);
  EXPECT_EQ(row->bin_pick, 2);
  ASSERT_NE(wb_->Bin(1), nullptr);
  EXPECT_EQ(wb_->Bin(1)->end, core::BinEnd::kEmpty);
  EXPECT_EQ(wb_->Bin(3), nullptr);
}

// Filters by the model that chose the grasp and by day, and the order by date; bad days are
// refused with the filter unchanged.
TEST_F(WorkbenchTest, FilterByModelAndDayAndOrderByDate) {
  // three more trials: two picked by model 2 (the forest) on other days, one imported trial made
  // before all the others
  std::vector<storage::TrialRecord> more = {AnalyticTrials()[0], AnalyticTrials()[1],
                                            AnalyticTrials()[2]};
  more[0].created_at = "2026-02-10T08:00:00.000Z";
  more[1].created_at = "2026-02-11T23:59:59.999Z";
  for (int k : {0, 1}) {
    more[static_cast<size_t>(k)].mode = storage::TrialMode::kDiscriminator;
    more[static_cast<size_t>(k)].model_id = 2;
  }
  more[2].created_at = "2025-12-31T12:00:00.000Z";
  const auto ids = wb_->store().AddTrials(more);  // 13, 14, 15
  wb_->Reload();
  ASSERT_EQ(wb_->rows().size(), 15u);
  EXPECT_EQ(wb_->Row(14)->created_at, "2026-02-11T23:59:59.999Z");
  EXPECT_EQ(wb_->Row(14)->chosen_by, 2);
  EXPECT_FALSE(wb_->Row(15)->chosen_by);
  ASSERT_EQ(wb_->models().size(), 2u);
  auto visible_ids = [&] {
    std::vector<int64_t> out;
    for (size_t i : wb_->visible()) out.push_back(wb_->rows()[i].id);
    return out;
  };
  RowFilter f;
  f.chosen_by = 2;
  wb_->SetFilter(f);
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{ids[0], ids[1]}));
  f.chosen_by = 0;  // chosen by no model: the twelve and the imported one
  wb_->SetFilter(f);
  EXPECT_EQ(wb_->visible().size(), 13u);
  f.chosen_by = 1;  // the SVM chose none
  wb_->SetFilter(f);
  EXPECT_TRUE(wb_->visible().empty());
  // days are inclusive at both ends, in UTC
  f = {};
  f.from_date = "2026-02-11";
  wb_->SetFilter(f);
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{ids[1]}));
  f.from_date = "2026-01-02";
  f.to_date = "2026-02-10";
  wb_->SetFilter(f);
  EXPECT_EQ(wb_->visible().size(), 13u);  // the twelve and trial 13
  f = {};
  f.to_date = "2025-12-31";
  wb_->SetFilter(f);
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{ids[2]}));
  // bad days: refused, naming the value, and the filter stays
  RowFilter bad;
  bad.from_date = "2026-13-01";
  EXPECT_THROW(
      {
        try {
          wb_->SetFilter(bad);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("2026-13-01"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
  bad.from_date = "2026-02-11";
  bad.to_date = "2026-02-10";
  EXPECT_THROW(wb_->SetFilter(bad), std::invalid_argument);
  EXPECT_EQ(wb_->filter().to_date, "2025-12-31");
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{ids[2]}));
  // newest first by date: 14, 13, then the twelve newest first, then the imported one of 2025
  wb_->SetFilter({});
  wb_->SetOrder(RowOrder::kDate);
  const auto by_date = visible_ids();
  ASSERT_EQ(by_date.size(), 15u);
  EXPECT_EQ(by_date[0], ids[1]);
  EXPECT_EQ(by_date[1], ids[0]);
  EXPECT_EQ(by_date[2], 12);
  EXPECT_EQ(by_date[13], 1);
  EXPECT_EQ(by_date[14], ids[2]);
  // the same through script lines
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "filter model=2 from=2026-02-11"));
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{ids[1]}));
  EXPECT_STREQ(view.from_day.data(), "2026-02-11");
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "filter model=none part=1"));
  EXPECT_TRUE(wb_->visible().empty());  // the analytic trials have no part
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter from=yesterday"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter model=0"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter from=2026-02-12 to=2026-02-11"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "order date"));
  EXPECT_EQ(wb_->order(), RowOrder::kDate);
  // most uncertain first: the forest's 1 - |2p - 1| falls along the list, and the rows no model
  // predicted (13 to 15 were added after both were trained) come last
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "filter"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "order uncertainty"));
  const auto& rows = wb_->rows();
  double previous = 2;
  for (size_t i : wb_->visible()) {
    const double u = app::Uncertainty(rows[i]);
    EXPECT_LE(u, previous) << rows[i].id;
    previous = u;
  }
  const TrialRow& first = rows[wb_->visible().front()];
  ASSERT_TRUE(first.rf);
  EXPECT_DOUBLE_EQ(app::Uncertainty(first), 1 - std::abs(2 * first.rf->score - 1));
  // and a filter on it: only rows at least this uncertain (none of the unpredicted ones); the
  // most uncertain row's value keeps it and the rows as unsure
  const double top = app::Uncertainty(first);
  ASSERT_GT(top, 0);
  RowFilter unsure;
  unsure.min_uncertainty = top;
  wb_->SetFilter(unsure);
  ASSERT_FALSE(wb_->visible().empty());
  size_t expected = 0;
  for (const auto& r : rows) expected += app::Uncertainty(r) >= top;
  EXPECT_EQ(wb_->visible().size(), expected);
  EXPECT_LT(expected, rows.size());
  for (size_t i : wb_->visible()) EXPECT_GE(app::Uncertainty(rows[i]), top) << rows[i].id;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "filter uncertainty=0.25"));
  EXPECT_EQ(wb_->filter().min_uncertainty, 0.25);
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter uncertainty=high"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter uncertainty=0.5x"));  // the whole text
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter part=12abc"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter model=2b"));
  EXPECT_EQ(wb_->filter().min_uncertainty, 0.25);  // unchanged by the refused lines
  TrialRow none;
  EXPECT_EQ(app::Uncertainty(none), -1);
  none.svm = core::Prediction{true, 0};
  EXPECT_EQ(app::Uncertainty(none), 1);  // on the SVM's boundary
}

TEST_F(WorkbenchTest, TheReviewQueuePutsTheLabelAgainstItsOutcomeFirst) {
  wb_->SetOrder(RowOrder::kReview);
  const auto& rows = wb_->rows();
  const auto& v = wb_->visible();
  for (size_t k = 1; k < v.size(); ++k)
    EXPECT_GE(rows[v[k - 1]].review_priority, rows[v[k]].review_priority);
  // trial 4 failed but is labelled success: at least 1 for that alone
  EXPECT_GE(wb_->Row(4)->review_priority, 1.0);
  EXPECT_EQ(rows[v.front()].id, 4);
  // the priority formula on hand-made rows
  app::TrialRow r;
  r.outcome = Outcome::kSuccess;
  r.label = Label::kSuccess;
  r.rf = core::Prediction{true, 0.5};
  r.svm = core::Prediction{false, -0.2};
  EXPECT_DOUBLE_EQ(app::ReviewPriority(r), 1.0 + 1.0);  // most uncertain, and they disagree
  r.rf = core::Prediction{true, 1.0};
  r.svm = core::Prediction{true, 0.3};
  EXPECT_DOUBLE_EQ(app::ReviewPriority(r), 0.0);
  RowFilter f;
  f.min_priority = 1.0;
  wb_->SetFilter(f);
  for (size_t i : wb_->visible()) EXPECT_GE(rows[i].review_priority, 1.0);
}

TEST_F(WorkbenchTest, ScriptLinesDriveTheSameActionsAndNameBadLines) {
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "select 5"));  // a success
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "label failure seen twice"));
  EXPECT_EQ(StoredLabel(5), Label::kFailure);
  EXPECT_EQ(wb_->store().History(5).back().reason, "seen twice");
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "undo"));
  EXPECT_EQ(StoredLabel(5), Label::kSuccess);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "redo"));
  EXPECT_EQ(StoredLabel(5), Label::kFailure);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "filter label=failure outcome=failure"));
  EXPECT_EQ(wb_->visible().size(), 5u);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "order review"));
  EXPECT_EQ(wb_->order(), RowOrder::kReview);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "view grasp"));
  EXPECT_EQ(view.preset, render::ViewPreset::kGrasp);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "layer segments on"));
  EXPECT_EQ(view.layers.coloring, render::CloudColoring::kSegment);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "panel help on"));
  EXPECT_TRUE(view.show_help);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "panel poses on"));
  EXPECT_EQ(view.open_poses, true);  // opened on the next frame, then the user's
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "# a comment"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, ""));
  for (const char* bad : {"select 99", "label maybe", "filter colour=red", "order random",
                          "view side", "layer bin sideways", "jump 3", "redo", "select"}) {
    const auto r = app::RunScriptLine(*wb_, view, bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().find(bad), std::string::npos) << r.error();
  }
  EXPECT_EQ(wb_->visible().size(), 5u);  // the bad filter left the filter as it was
}

// Each pose's line in the Trial panel (and `binpick show`): its verdict, the gates it failed
// and the values they judged.
TEST(PoseText, SaysWhichGatesRejectedAPoseAndByWhatValues) {
  storage::PartPoseRecord p;
  p.error = 0.0012;
  p.inlier_fraction = 0.96;
  p.violations = 0.01;
  p.outside = 0.0;
  p.rejected_by.emplace();
  EXPECT_EQ(app::PoseText(p),
            "accepted: error 1.2 mm, inliers 96 %, seen through 1 %, 0.0 mm out of the bin");
  p.accepted = false;
  p.error = 0.0081;
  p.rejected_by = std::vector<std::string>{"error", "ambiguous"};
  EXPECT_EQ(app::PoseText(p),
            "rejected by error, ambiguous: error 8.1 mm, inliers 96 %, seen "
            "through 1 %, 0.0 mm out of the bin");
  // a pose stored before the gates were kept
  storage::PartPoseRecord old;
  old.accepted = false;
  old.error = 0.009;
  EXPECT_EQ(app::PoseText(old), "rejected (gates not stored): error 9.0 mm");
}

// Clicking a cell of the failure breakdown, or of the model's confusion matrix, filters the
// browser to exactly that cell's trials (the headless script's breakdown and confusion lines)
TEST_F(WorkbenchTest, ACellOfTheFailureBreakdownOrConfusionMatrixFiltersTheBrowser) {
  app::ViewState view;
  auto run = [&](const std::string& line) {
    const auto r = app::RunScriptLine(*wb_, view, line);
    EXPECT_TRUE(r) << r.error();
  };
  auto visible_ids = [&] {
    std::vector<int64_t> ids;
    for (size_t i : wb_->visible()) ids.push_back(wb_->rows()[i].id);
    return ids;
  };
  run("panel failures on");
  EXPECT_TRUE(view.failures.open);
  const app::FailureBreakdown& b = app::EnsureBreakdown(*wb_, view.failures);
  EXPECT_EQ(b.executed, 12);
  EXPECT_EQ(b.failures, 6);
  // the largest cell first: the six successes; then the failures' cells
  ASSERT_GE(b.cells.size(), 5u);
  EXPECT_EQ(b.cells[0].result, core::PickResult::kSuccess);
  // every cell shows exactly its trials; the dropped picks are ids 4 and 8
  std::vector<int64_t> dropped;
  for (size_t k = 0; k < b.cells.size(); ++k) {
    run("breakdown " + std::to_string(k));
    EXPECT_EQ(visible_ids(), b.cells[k].trials) << "cell " << k;
    ASSERT_TRUE(wb_->filter().trials);
    if (b.cells[k].result == core::PickResult::kDropped) {
      EXPECT_NE(wb_->filter().trials_what.find("dropped / slipped"), std::string::npos)
          << wb_->filter().trials_what;
      dropped.insert(dropped.end(), b.cells[k].trials.begin(), b.cells[k].trials.end());
    }
  }
  std::sort(dropped.begin(), dropped.end());
  EXPECT_EQ(dropped, (std::vector<int64_t>{4, 8}));
  // a confusion cell: failures the model predicted to succeed (its false positives)
  run("confusion failure success");
  std::vector<int64_t> expected;
  for (const app::PickRow& r : b.picks)
    if (!r.success && r.predicted_success == true) expected.push_back(r.trial);
  EXPECT_EQ(visible_ids(), expected);
  run("confusion success success");
  expected.clear();
  for (const app::PickRow& r : b.picks)
    if (r.success && r.predicted_success == true) expected.push_back(r.trial);
  EXPECT_EQ(visible_ids(), expected);
  EXPECT_FALSE(expected.empty());
  // the browser's own filters by result and cause
  run("filter result=missed");
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{2, 6, 10}));
  run("filter cause=neighbour-on-closing");
  EXPECT_EQ(visible_ids(), (std::vector<int64_t>{6}));
  run("filter");
  EXPECT_EQ(wb_->visible().size(), 12u);
  // bad lines name themselves and change nothing
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "breakdown 99"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "confusion maybe success"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "filter result=exploded"));
  EXPECT_EQ(wb_->visible().size(), 12u);
}

// The Replay panel: a simulated pick executed again on a worker thread, then shown frame by
// frame in the 3D view; a trial that cannot be replayed says why
TEST(WorkbenchReplayTest, ASimulatedPickIsReplayedAndShownFrameByFrame) {
  binpick::testing::TestDir dir("binpick_workbench_replay_");
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(std::system((std::string(BINPICK_EXE) + " collect " + store +
                         " --trials 4 --seed 11 --fresh-pile > /dev/null 2>&1")
                            .c_str()),
            0);
  auto opened = Workbench::Open(store, "tester");
  ASSERT_TRUE(opened) << opened.error();
  Workbench& wb = *opened.value();
  app::ViewState view;
  auto run = [&](const std::string& line) {
    const auto r = app::RunScriptLine(wb, view, line);
    EXPECT_TRUE(r) << r.error();
  };
  // a pick that ran its course (a blocked one stops at the collision stop, early)
  int64_t executed = 0;
  for (const TrialRow& r : wb.rows())
    if (r.result && *r.result != core::PickResult::kBlocked && executed == 0) executed = r.id;
  ASSERT_GT(executed, 0);
  run("select " + std::to_string(executed));
  run("replay");
  ASSERT_TRUE(view.replay.ready()) << view.replay.message;
  EXPECT_TRUE(view.replay.recorded->comparison.reproduced());
  const auto& frames = view.replay.recorded->frames;
  EXPECT_GT(frames.size(), 100u);  // a frame every 20 ms of a 2.5 s pick
  run("frame 30");
  EXPECT_EQ(view.replay.frame, 30);
  run("frame 100000");  // clamped to the last
  EXPECT_EQ(view.replay.frame, static_cast<int>(frames.size()) - 1);
  // the frame's scene: the bin, the parts in it with the target, the gripper
  const render::Scene* scene = app::internal::ReplayScene(view.replay);
  ASSERT_NE(scene, nullptr);
  int targets = 0, grippers = 0;
  for (const auto& m : scene->meshes) {
    targets += m.name == "target";
    grippers += m.name == "gripper";
  }
  EXPECT_EQ(grippers, 3);
  EXPECT_LE(targets, 1);  // a target carried out of the view is not drawn
  run("replay off");
  EXPECT_FALSE(view.replay.ready());
  EXPECT_FALSE(app::RunScriptLine(wb, view, "frame 3"));  // nothing shown
  // a trial that found nothing to pick cannot be replayed: the line says why
  for (const TrialRow& r : wb.rows()) {
    if (r.result) continue;
    run("select " + std::to_string(r.id));
    const auto bad = app::RunScriptLine(wb, view, "replay");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().find("was not executed"), std::string::npos) << bad.error();
  }
}

TEST_F(WorkbenchTest, RetrainOnAWorkerThreadThenKeepOrDiscard) {
  app::ViewState view;
  const size_t models = wb_->store().ListModels().size();
  const auto old_svm = wb_->newest_svm();
  // relabel first: the new model is trained on today's labels
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "select 4"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "label failure"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "retrain svm 3"));
  const auto twice = app::RunScriptLine(*wb_, view, "retrain rf");
  ASSERT_FALSE(twice);  // one training at a time
  EXPECT_NE(twice.error().find("running or waiting"), std::string::npos) << twice.error();
  // the progress counts models: the final one and one per fold, all done once it is trained
  ASSERT_TRUE(view.retrain.progress);
  EXPECT_EQ(view.retrain.progress->total, 4);
  app::PollRetrain(view.retrain, true);
  EXPECT_EQ(view.retrain.progress->done, 4);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "keep"));
  ASSERT_EQ(wb_->store().ListModels().size(), models + 1);
  ASSERT_TRUE(wb_->newest_svm());
  EXPECT_NE(*wb_->newest_svm(), *old_svm);
  // the kept model has its training set with the new label version, and its predictions
  const auto items = wb_->store().TrainingSet(*wb_->newest_svm());
  ASSERT_EQ(items.size(), 12u);
  EXPECT_EQ(items[3].trial_id, 4);
  EXPECT_EQ(items[3].label, Label::kFailure);
  EXPECT_EQ(items[3].label_version, 1);
  EXPECT_TRUE(wb_->Row(1)->svm);
  const auto cv = nlohmann::json::parse(wb_->store().LoadModel(*wb_->newest_svm())->cv_json);
  EXPECT_EQ(cv["folds"].get<int>(), 3);
  // discard stores nothing
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "retrain rf 0"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "discard"));
  EXPECT_EQ(wb_->store().ListModels().size(), models + 1);
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "keep"));
  // one class only: a clear refusal, nothing started
  for (int id = 1; id <= 12; ++id) {
    ASSERT_TRUE(wb_->Select(id));
    ASSERT_TRUE(wb_->Relabel(Label::kSuccess));
  }
  const auto one = app::RunScriptLine(*wb_, view, "retrain svm");
  ASSERT_FALSE(one);
  EXPECT_NE(one.error().find("cannot train"), std::string::npos) << one.error();
  EXPECT_FALSE(view.retrain.running());
}

// The retrain panel's operating point: chosen on the waiting model's cross-validated curve,
// kept with the model; the confusion matrix kept is that threshold's.
TEST_F(WorkbenchTest, RetrainKeepsTheOperatingPointTheOperatorChose) {
  for (int copy = 0; copy < 4; ++copy) wb_->store().AddTrials(AnalyticTrials());  // 60 in all
  wb_->Reload();
  app::ViewState view;
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "operating-point 0.9"));  // nothing waiting
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "retrain svm 5"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "wait"));
  ASSERT_TRUE(view.retrain.result);
  ASSERT_FALSE(view.retrain.result->curve.empty());
  EXPECT_EQ(view.retrain.point, -1);  // the learner's default until the operator moves it
  const auto bad = app::RunScriptLine(*wb_, view, "operating-point 1.5");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("(0, 1]"), std::string::npos) << bad.error();
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "operating-point 0.9"));
  ASSERT_GE(view.retrain.point, 0);
  const core::OperatingPoint chosen =
      view.retrain.result->curve[static_cast<size_t>(view.retrain.point)];
  EXPECT_GE(*chosen.precision(), 0.9);
  EXPECT_GE(chosen.predicted_success, app::kMinOperatingPointSupport);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "keep"));
  const auto kept = wb_->store().LoadModel(*wb_->newest_svm());
  ASSERT_TRUE(kept);
  const auto model = core::DeserializeModel(kept->bytes);
  EXPECT_EQ(model->threshold(), chosen.threshold);
  const auto cv = nlohmann::json::parse(kept->cv_json);
  EXPECT_EQ(cv["threshold"].get<double>(), chosen.threshold);
  const auto pooled = app::CrossValidatedConfusion(kept->cv_json);
  ASSERT_TRUE(pooled);
  EXPECT_EQ(pooled->succeeded_identified_success, chosen.true_positives);
  EXPECT_EQ(pooled->succeeded_identified_success + pooled->failed_identified_success,
            chosen.predicted_success);
  // the stored curve holds the point the operator chose, at the model's threshold
  EXPECT_EQ(app::PointAt(app::StoredCurve(kept->cv_json), model->threshold()), chosen);
}

TEST_F(WorkbenchTest, RunTheSimulatedCellFromTheGuiAndCancelIt) {
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "run collect 2 5"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "run collect 2 5"));  // one run at a time
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "wait"));
  EXPECT_EQ(wb_->rows().size(), 14u);  // the new trials are in the browser
  EXPECT_EQ(wb_->rows().back().source, storage::TrialSource::kSimulated);
  // cancel ends the run after the current trial, with what was written kept
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "run collect 40 6"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "cancel"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "wait"));
  EXPECT_LT(wb_->rows().size(), 14u + 40u);
  EXPECT_EQ(static_cast<int>(wb_->rows().size()), 14 + view.run.progress->trials.load());
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "cancel"));
  // pick needs a model of the store: there is one, the newest forest
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "run pick 1 7"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "wait"));
  const auto last = wb_->store().LoadTrial(wb_->rows().back().id, false);
  ASSERT_TRUE(last->model_id);
  EXPECT_EQ(*last->model_id, *wb_->newest_rf());
}

TEST_F(WorkbenchTest, TheRunPanelPicksOnACellServerAndSaysWhenItCannotReachOne) {
  // the simulated cell behind the cell protocol, in this process, on a free loopback port
  app::Rig rig = app::MakeRig("l_bracket", app::Perception::kCloud);
  cell_rpc::ServerOptions options;
  options.listen = "127.0.0.1:0";
  auto server = cell_rpc::CellServer::Start(*rig.cell, rig.info, options);
  ASSERT_TRUE(server) << server.error();
  const std::string url = "grpc://127.0.0.1:" + std::to_string(server.value()->port());
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "run collect 2 5 " + url));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "wait"));
  EXPECT_EQ(view.run.request.cell, url);
  ASSERT_EQ(wb_->rows().size(), 14u);
  const auto last = wb_->store().LoadTrial(wb_->rows().back().id, false);
  EXPECT_EQ(last->source, storage::TrialSource::kSimulated);  // the cell says it is simulated
  EXPECT_EQ(last->source_detail.rfind("simulated MuJoCo cell, training mode", 0), 0u);
  // a cell that is not there is the run's one-line error, and nothing is written
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "run collect 1 5 http://nowhere:1"));
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "run collect 1 5 grpc://127.0.0.1:1?timeout=1"));
  const auto stopped = app::RunScriptLine(*wb_, view, "wait");
  ASSERT_FALSE(stopped);
  EXPECT_NE(stopped.error().find("connect: no connection within 1 s"), std::string::npos)
      << stopped.error();
  EXPECT_EQ(wb_->rows().size(), 14u);
}

// Draws the workbench after `script` and compares it with tests/data/golden/<name>.png
// (BINPICK_UPDATE_GOLDEN=1 rewrites it); also checks that the same state gives the same pixels.
void ExpectGoldenWindow(Workbench& wb, const std::vector<std::string>& script,
                        const std::string& name) {
  auto ui = render::HeadlessUi::Create();
  ASSERT_TRUE(ui) << ui.error();
  app::TrialAssetCache assets(wb.store());
  app::ViewState view;
  for (const std::string& line : script) ASSERT_TRUE(app::RunScriptLine(wb, view, line)) << line;
  const render::Image im = ui.value()->Frame(
      1280, 800, [&] { app::DrawWorkbench(wb, view, ui.value()->renderer(), assets); }, 3);
  const render::Image again = ui.value()->Frame(
      1280, 800, [&] { app::DrawWorkbench(wb, view, ui.value()->renderer(), assets); }, 3);
  EXPECT_EQ(im.rgba, again.rgba);
  binpick::testing::ExpectGolden(im, name);
}

TEST_F(WorkbenchTest, TheHeadlessWindowMatchesItsGoldenImages) {
  // the trial view with its grasp close-up, histogram and SVM plane
  ExpectGoldenWindow(*wb_, {"select 4", "view grasp", "panel history off"}, "gui_grasp");
  // the review queue from the top, by segment, with the help over it
  ExpectGoldenWindow(*wb_,
                     {"order review", "next", "view top", "layer segments on", "panel history off",
                      "panel help on"},
                     "gui_review_help");
  // the review session after one correction, the next suspect's evidence
  ExpectGoldenWindow(*wb_, {"review rf 3", "review failure", "panel history off"},
                     "gui_review_session");
  // the failure breakdown beside the browser filtered to its dropped picks
  ExpectGoldenWindow(
      *wb_, {"panel failures on", "filter result=dropped", "select 4", "panel history off"},
      "gui_failures");
}

// The review session: the suspect queue ranked out of fold, its first trial the one labelled
// against its features (trial 4), verdicts that confirm or correct with the reviewer's name,
// back steps that take them back (a correction undone in the store), the progress line, and
// the window with the panel against its golden image.
TEST_F(WorkbenchTest, TheReviewSessionStepsThroughTheSuspectQueue) {
  app::ViewState view;
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "review knn"));
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "review success"));  // no queue yet
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "review rf 3"));
  ASSERT_TRUE(view.review.queue);
  EXPECT_EQ(view.review.length(), 3);
  ASSERT_NE(app::CurrentSuspect(view.review), nullptr);
  EXPECT_EQ(app::CurrentSuspect(view.review)->trial_id, 4);
  EXPECT_EQ(wb_->selected(), 4);
  EXPECT_GT(app::CurrentSuspect(view.review)->model_doubt, 0.5);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "review failure replay shows it dropped"));
  EXPECT_EQ(StoredLabel(4), Label::kFailure);
  const auto history = wb_->store().History(4);
  EXPECT_EQ(history.back().changed_by, "tester");
  EXPECT_EQ(history.back().reason, "replay shows it dropped");
  EXPECT_EQ(app::ReviewProgress(view.review), "1 of 3 reviewed, 0 confirmed, 1 corrected");
  // the next one confirmed as it is labelled
  const int64_t second = app::CurrentSuspect(view.review)->trial_id;
  EXPECT_EQ(wb_->selected(), second);
  const Label as_is = StoredLabel(second);
  ASSERT_TRUE(app::RunScriptLine(*wb_, view,
                                 std::string("review ") + std::string(storage::LabelName(as_is))));
  EXPECT_EQ(StoredLabel(second), as_is);
  EXPECT_EQ(app::ReviewProgress(view.review), "2 of 3 reviewed, 1 confirmed, 1 corrected");
  // back twice: the confirmation taken back, then the correction undone in the store
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "review back"));
  EXPECT_EQ(app::ReviewProgress(view.review), "1 of 3 reviewed, 0 confirmed, 1 corrected");
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "review back"));
  EXPECT_EQ(StoredLabel(4), Label::kSuccess);
  EXPECT_EQ(wb_->selected(), 4);
  EXPECT_EQ(app::ReviewProgress(view.review), "0 of 3 reviewed, 0 confirmed, 0 corrected");
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "review back"));
  // to the end: then a verdict is an error
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "review failure"));
  for (int k = 0; k < 2; ++k) {
    const Label l = StoredLabel(app::CurrentSuspect(view.review)->trial_id);
    ASSERT_TRUE(app::RunScriptLine(*wb_, view,
                                   std::string("review ") + std::string(storage::LabelName(l))));
  }
  EXPECT_EQ(app::CurrentSuspect(view.review), nullptr);
  EXPECT_FALSE(app::RunScriptLine(*wb_, view, "review success"));
  EXPECT_EQ(StoredLabel(4), Label::kFailure);
}

// The 3D view is drawn again only when something changed; while the camera moves it is drawn
// cheaply (half size, DrawOptions::Interactive()), and in full on the first frame it stands still.
TEST_F(WorkbenchTest, TheViewIsDrawnCheaplyWhileItMovesAndInFullWhenItStops) {
  auto ui = render::HeadlessUi::Create();
  ASSERT_TRUE(ui) << ui.error();
  app::TrialAssetCache assets(wb_->store());
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb_, view, "select 4"));
  auto frame = [&] {
    return ui.value()->Frame(
        1280, 800, [&] { app::DrawWorkbench(*wb_, view, ui.value()->renderer(), assets); }, 1);
  };
  frame();
  frame();
  const render::Image rest = frame();
  const int drawn = view.redraws;
  EXPECT_TRUE(view.drawn.full);
  // standing still: no 3D redraw at all, the same picture
  EXPECT_EQ(frame().rgba, rest.rgba);
  EXPECT_EQ(view.redraws, drawn);
  // the user drags: each frame draws the view again, cheaply
  const render::OrbitCamera before = view.camera;
  view.camera.Orbit(40, 0);
  const render::Image moving = frame();
  EXPECT_EQ(view.redraws, drawn + 1);
  EXPECT_FALSE(view.drawn.full);
  EXPECT_NE(moving.rgba, rest.rgba);
  // the drag ends where it began: one full redraw gives the picture at rest again
  view.camera = before;
  frame();
  EXPECT_FALSE(view.drawn.full);  // the camera moved back this frame
  const render::Image settled = frame();
  EXPECT_TRUE(view.drawn.full);
  EXPECT_EQ(view.redraws, drawn + 3);
  EXPECT_EQ(settled.rgba, rest.rgba);
  frame();
  EXPECT_EQ(view.redraws, drawn + 3);
  // the window's way: the full picture drawn over the frames after the camera stops, the cheap
  // one showing meanwhile, and then the same picture as drawn at once
  view.draw_in_steps = true;
  view.camera.Orbit(40, 0);
  frame();
  EXPECT_FALSE(view.drawn.full);
  view.camera = before;
  frame();  // moved back: cheap again
  int frames = 0;
  render::Image stepped;
  do {
    stepped = frame();
    ++frames;
  } while (!view.drawn.full && frames < 50);
  EXPECT_TRUE(view.drawn.full);
  // 631 points, one step of them: the start, the points, the lines, the translucent items a few
  // a frame, the end
  EXPECT_GE(frames, 5);
  EXPECT_LE(frames, 10);
  EXPECT_EQ(stepped.rgba, rest.rgba);
}

TEST_F(WorkbenchTest, TheRealWindowOpensUnderXvfb) {
  if (std::system("command -v xvfb-run > /dev/null") != 0)
    GTEST_FAIL() << "xvfb-run is missing (apt-get install xvfb)";
  const fs::path shot = dir_.path() / "window.png";
  const std::string cmd = "xvfb-run -a -s '-screen 0 1400x900x24' " + std::string(BINPICK_EXE) +
                          " gui " + path_ + " --frames 4 --size 1280x800 --snapshot " +
                          shot.string() + " > " + (dir_.path() / "out.txt").string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd;
  const auto im = render::ReadPng(shot);
  ASSERT_TRUE(im) << im.error();
  EXPECT_EQ(im.value().width, 1280);
  EXPECT_EQ(im.value().height, 800);
  // the window drew the workbench: the trial browser's title bar and a lit 3D view, not black
  size_t lit = 0;
  for (size_t i = 0; i < im.value().rgba.size(); i += 4)
    lit += im.value().rgba[i] + im.value().rgba[i + 1] > 100;
  EXPECT_GT(lit, im.value().rgba.size() / 4 / 20);
}

TEST(GuiCliTest, WithoutADisplayTheWindowSaysWhatToDoInstead) {
  binpick::testing::TestDir dir("binpick_guicli_");
  const std::string store = (dir.path() / "e.db").string();
  ASSERT_TRUE(storage::Store::Open(store, storage::Store::Mode::kCreate));
  const std::string cmd = "env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(BINPICK_EXE) +
                          " gui " + store + " 2> " + (dir.path() / "err.txt").string();
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
  std::ifstream in(dir.path() / "err.txt");
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("--headless"), std::string::npos) << err;
}

}  // namespace
