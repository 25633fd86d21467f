// The GUI's Run panel and the command line pick through one engine: the same seed and
// settings give the same trials from `run collect|pick` in a workbench script as from
// `binpick collect|pick`, whatever the number of workers.
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app/gui/view.h"
#include "app/gui/workbench.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "core/file_io.h"
#include "storage/store.h"
#include "tests/test_dir.h"

namespace binpick {
namespace {

// What makes a trial the same trial: its pile, its place in the pile, what it decided and how
// the pick ended.
struct TrialKey {
  std::optional<uint64_t> pile_seed;
  std::optional<int> pile_pick;
  storage::TrialStatus status;
  std::optional<int> chosen;
  storage::Outcome outcome;
  std::optional<int64_t> model;
  std::string detail;
  bool operator==(const TrialKey&) const = default;
};

std::vector<TrialKey> Trials(const std::string& location) {
  auto store = app::OpenStore(location);
  std::vector<TrialKey> out;
  for (const auto& row : store->ListTrials({})) {
    const auto t = store->LoadTrial(row.id, false);
    out.push_back({t->pile_seed, t->pile_pick, t->status, t->chosen_candidate, t->outcome,
                   t->model_id, t->source_detail});
  }
  return out;
}

int Binpick(const std::string& args) {
  return std::system((std::string(BINPICK_EXE) + " " + args + " > /dev/null").c_str());
}

// Runs `line` in a workbench script on the store and waits for it.
void RunInGui(const std::string& location, const std::string& line) {
  auto wb = app::Workbench::Open(location, "tester");
  ASSERT_TRUE(wb) << wb.error();
  app::ViewState view;
  ASSERT_TRUE(app::RunScriptLine(*wb.value(), view, line)) << line;
  const auto waited = app::RunScriptLine(*wb.value(), view, "wait");
  ASSERT_TRUE(waited) << waited.error();
}

TEST(RunEngineTest, TheRunPanelCollectsAndPicksTheTrialsTheCommandLineDoes) {
  testing::TestDir dir("binpick_run_engine_");
  const std::string gui = (dir.path() / "gui.db").string(), cli = (dir.path() / "cli.db").string();
  ASSERT_EQ(Binpick("init " + gui), 0);
  // collect: the panel with one worker, the command line with two
  RunInGui(gui, "run collect 6 21 perception=cloud workers=1");
  ASSERT_EQ(Binpick("collect " + cli + " --trials 6 --seed 21 --perception cloud --workers 2"), 0);
  const std::vector<TrialKey> collected = Trials(gui);
  ASSERT_EQ(collected.size(), 6u);
  EXPECT_EQ(collected, Trials(cli));
  // more than one pile, and picks after the first of a pile: the runs went through piles alike
  EXPECT_NE(collected.front().pile_seed, collected.back().pile_seed);
  // pick with the same model in each store, on fresh piles, stopping on predicted failure
  const auto bytes = core::ReadBinaryFile(std::string(BINPICK_TEST_DATA_DIR) + "/model-svm.bpm");
  ASSERT_TRUE(bytes) << bytes.error();
  for (const std::string& s : {gui, cli}) {
    storage::ModelRecord model;
    model.kind = core::ModelKind::kLinearSvm;
    model.bytes = bytes.value();
    EXPECT_EQ(app::OpenStore(s)->AddModel(model, {}), 1);
  }
  RunInGui(gui, "run pick 4 22 perception=cloud workers=2 fresh-pile stop-on-predicted-failure");
  ASSERT_EQ(Binpick("pick " + cli + " --model 1 --trials 4 --seed 22 --perception cloud " +
                    "--fresh-pile --stop-on-predicted-failure --workers 1"),
            0);
  const std::vector<TrialKey> picked = Trials(gui);
  ASSERT_EQ(picked.size(), 10u);
  EXPECT_EQ(picked, Trials(cli));
  EXPECT_EQ(picked.back().model, std::optional<int64_t>(1));
}

TEST(RunEngineTest, TheRunPanelPicksWithTheNewestModelWhateverItsKindOrTheOneAskedFor) {
  testing::TestDir dir("binpick_run_engine_");
  const std::string location = (dir.path() / "s.db").string();
  ASSERT_EQ(
      Binpick("collect " + location + " --trials 30 --seed 3 --perception cloud --fresh-pile"), 0);
  {
    auto store = app::OpenStore(location);
    app::TrainingParams params;
    app::TrainIntoStore(*store, core::ModelKind::kRandomForest, params, 0);  // model 1
    app::TrainIntoStore(*store, core::ModelKind::kBoostedTrees, params, 0);  // model 2, newest
  }
  RunInGui(location, "run pick 1 4 perception=cloud");
  RunInGui(location, "run pick 1 5 perception=cloud model=1");
  auto store = app::OpenStore(location);
  const auto rows = store->ListTrials({});
  ASSERT_EQ(rows.size(), 32u);
  EXPECT_EQ(store->LoadTrial(rows[rows.size() - 2].id, false)->model_id, std::optional<int64_t>(2));
  EXPECT_EQ(store->LoadTrial(rows.back().id, false)->model_id, std::optional<int64_t>(1));
  // a model the store does not hold is the panel's error, and nothing runs
  auto wb = app::Workbench::Open(location, "tester");
  ASSERT_TRUE(wb) << wb.error();
  app::ViewState view;
  const auto missing = app::RunScriptLine(*wb.value(), view, "run pick 1 6 model=9");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("model 9"), std::string::npos) << missing.error();
}

}  // namespace
}  // namespace binpick
