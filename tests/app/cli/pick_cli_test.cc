// The live pipeline's commands (collect, pick, experiment), run as a user would, and the store
// records they write.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/discriminator.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/app/cli/shared_fixture.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::storage::Store;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

class PickCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  std::unique_ptr<Store> Open(const std::string& path) {
    auto s = Store::Open(path, Store::Mode::kOpenExisting);
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return std::move(s).value();
  }
  binpick::testing::TestDir test_dir_{"binpick_pickcli_"};
  const fs::path& dir_ = test_dir_.path();
};

// (cloud perception: its gates' limits are the ones checked below)
TEST_F(PickCliTest, CollectRecordsEveryTrialWithWhatTheGuiNeeds) {
  const CliRun r = Binpick("collect " + P("s.db") + " --trials 4 --seed 3 --perception cloud");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("4 trials"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trials/hour"), std::string::npos) << r.out;
  auto store = Open(P("s.db"));
  ASSERT_EQ(store->TrialCount(), 4);
  EXPECT_TRUE(store->CheckIntegrity()) << store->CheckIntegrity().error();
  int executed = 0, with_poses = 0, accepted_poses = 0, rejected_poses = 0;
  for (int64_t id = 1; id <= 4; ++id) {
    const auto t = store->LoadTrial(id);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->mode, binpick::storage::TrialMode::kTraining);
    ASSERT_TRUE(t->depth);
    EXPECT_FALSE(t->segments.empty());
    ASSERT_TRUE(t->pile_seed);
    EXPECT_EQ(t->seed, t->pile_seed);
    ASSERT_FALSE(t->timings.empty());
    EXPECT_EQ(t->timings.front().first, "cloud");
    with_poses += !t->poses.empty();
    for (const auto& p : t->poses) {
      ASSERT_TRUE(p.segment);
      EXPECT_LT(*p.segment, static_cast<int>(t->segments.size()));
      EXPECT_EQ(p.accepted, p.error <= 0.007 && p.accepted);  // accepted implies the paper's gate
      // what the gates judged is kept: a rejected pose names the gates it failed, by its values
      ASSERT_TRUE(p.rejected_by);
      ASSERT_TRUE(p.violations && p.outside);
      EXPECT_EQ(p.accepted, p.rejected_by->empty());
      for (const std::string& gate : *p.rejected_by) {
        if (gate == "error") {
          EXPECT_GT(p.error, 0.007);
        } else if (gate == "violations") {
          EXPECT_GT(*p.violations, 0.15);
        } else if (gate == "outside") {
          EXPECT_GT(*p.outside, 0.002);
        }
      }
      ++(p.accepted ? accepted_poses : rejected_poses);
    }
    for (const auto& c : t->candidates) {
      EXPECT_TRUE(t->poses[static_cast<size_t>(c.object)].accepted);  // only from accepted poses
      if (c.fate == binpick::core::CandidateFate::kChosen ||
          c.fate == binpick::core::CandidateFate::kLowerIndex) {
        EXPECT_EQ(c.joints.size(), 6u);  // the arm reached it
        EXPECT_TRUE(c.features);
      }
    }
    if (t->status == binpick::storage::TrialStatus::kExecuted) {
      ++executed;
      ASSERT_TRUE(t->chosen_candidate);
      EXPECT_NE(t->outcome, binpick::storage::Outcome::kUnknown);
      EXPECT_TRUE(t->features);
    } else {
      EXPECT_EQ(t->status, binpick::storage::TrialStatus::kNothingToPick);
      EXPECT_EQ(t->outcome, binpick::storage::Outcome::kUnknown);
    }
  }
  EXPECT_GE(with_poses, 1);
  EXPECT_GE(accepted_poses, 1);
  EXPECT_GE(rejected_poses, 1);
  // `show` gives each pose's verdict
  const CliRun show = Binpick("show " + P("s.db") + " 1");
  ASSERT_EQ(show.code, 0) << show.err;
  EXPECT_NE(show.out.find("    pose 0: "), std::string::npos) << show.out;
  EXPECT_NE(show.out.find(", inliers "), std::string::npos) << show.out;
  // the same pile is picked again after a pick; a new pile starts after nothing-to-pick
  const auto t2 = store->LoadTrial(2);
  const auto t1 = store->LoadTrial(1);
  if (t1->status == binpick::storage::TrialStatus::kExecuted) {
    EXPECT_EQ(t2->pile_seed, t1->pile_seed);
    EXPECT_EQ(*t2->pile_pick, *t1->pile_pick + 1);
  } else {
    EXPECT_NE(t2->pile_seed, t1->pile_seed);
    EXPECT_EQ(*t2->pile_pick, 0);
  }
  // the same seed gives the same trials: TheSameTrialsWithOneAndTwoWorkers
}

TEST_F(PickCliTest, FreshPileStartsANewPileEveryTrial) {
  ASSERT_EQ(Binpick("collect " + P("f.db") + " --trials 3 --seed 5 --fresh-pile").code, 0);
  auto store = Open(P("f.db"));
  const auto a = store->LoadTrial(1), b = store->LoadTrial(2), c = store->LoadTrial(3);
  EXPECT_NE(a->pile_seed, b->pile_seed);
  EXPECT_NE(b->pile_seed, c->pile_seed);
  EXPECT_EQ(*c->pile_pick, 0);
  // the default perception
  EXPECT_NE(a->source_detail.find("frame perception"), std::string::npos) << a->source_detail;
}

// A run with the arm's limits of its own keeps them with its cell, so its picks replay on
// that cell as they were made, without --on-current-cell.
TEST_F(PickCliTest, PicksMadeWithOtherArmLimitsReplayOnTheCellThatMadeThem) {
  const CliRun r = Binpick("collect " + P("arm.db") +
                           " --trials 3 --seed 8 --fresh-pile --perception cloud "
                           "--arm-force-limit 9 --collision-stop 35 --workers 1");
  ASSERT_EQ(r.code, 0) << r.err;
  auto store = Open(P("arm.db"));
  int replayed = 0;
  for (const auto& row : store->ListTrials({})) {
    const auto t = store->LoadTrial(row.id, false);
    ASSERT_TRUE(t->cell_id);
    const auto cell = store->LoadCell(*t->cell_id);
    ASSERT_TRUE(cell);
    EXPECT_NE(cell->settings_json.find("\"arm_force_limit\":9.0"), std::string::npos)
        << cell->settings_json;
    if (t->status != binpick::storage::TrialStatus::kExecuted) continue;
    const CliRun replay = Binpick("replay " + P("arm.db") + " " + std::to_string(row.id));
    EXPECT_EQ(replay.code, 0) << replay.err;
    EXPECT_NE(replay.out.find("reproduced"), std::string::npos) << replay.out;
    EXPECT_EQ(replay.out.find("NOT reproduced"), std::string::npos) << replay.out;
    ++replayed;
  }
  EXPECT_GT(replayed, 0) << "seed 8 executed no pick to replay";
}

TEST_F(PickCliTest, EachTrialRecordsWhichPerceptionMadeIt) {
  ASSERT_EQ(
      Binpick("collect " + P("fr.db") + " --trials 2 --seed 5 --fresh-pile --perception frame")
          .code,
      0);
  auto store = Open(P("fr.db"));
  for (int64_t id = 1; id <= 2; ++id) {
    const auto t = store->LoadTrial(id);
    ASSERT_TRUE(t);
    EXPECT_NE(t->source_detail.find("frame perception"), std::string::npos) << t->source_detail;
    for (const auto& p : t->poses) {
      ASSERT_TRUE(p.segment);
      EXPECT_EQ(p.accepted, p.error <= 0.007 && p.accepted);
    }
  }
  // an unknown way is refused by name, and nothing is written
  const CliRun bad = Binpick("collect " + P("bad.db") + " --trials 1 --perception lidar");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("lidar"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(P("bad.db")));
}

// One experiment's store (2 baseline picks, 8 and 8 training picks, 2 test picks each), made once
// per build (tests/app/cli/shared_fixture.h) and copied by each test that writes to it; its output
// in out-0.txt.
class ExperimentCliTest : public PickCliTest {
 protected:
  // made in SetUp, not SetUpTestSuite: a failure there is each test's failure, while one in
  // SetUpTestSuite makes googletest skip the tests and ctest count them as skipped
  static void TearDownTestSuite() {
    delete experiment_;
    experiment_ = nullptr;
  }
  void SetUp() override {
    if (experiment_ == nullptr) experiment_ = new fs::path(binpick::testing::ExperimentFixture());
    ASSERT_FALSE(experiment_->empty()) << "the experiment's store could not be made";
    fs::copy_file(*experiment_ / "e.db", dir_ / "e.db");
  }
  static std::string Output() { return binpick::testing::FixtureOutput(*experiment_); }
  static fs::path* experiment_;
};
fs::path* ExperimentCliTest::experiment_ = nullptr;

TEST_F(ExperimentCliTest, PrintsBothTablesEveryRateWithItsIntervalAndStoresBothModels) {
  const std::string out = Output();
  EXPECT_NE(out.find("every phase 2 times"), std::string::npos) << out;
  EXPECT_NE(out.find("Table I (linear SVM)"), std::string::npos) << out;
  EXPECT_NE(out.find("Table II (random forest)"), std::string::npos) << out;
  EXPECT_NE(out.find(", 2 picks executed"), std::string::npos) << out;
  // every rate with its interval; each model's test picks against the baseline by the z-test
  EXPECT_NE(out.find("  baseline without discriminator: "), std::string::npos) << out;
  EXPECT_NE(out.find("] of 2\n"), std::string::npos) << out;
  for (const char* kind : {"svm", "rf"}) {
    const size_t at = out.find(std::string("  with the ") + kind + ": ");
    ASSERT_NE(at, std::string::npos) << out;
    const std::string line = out.substr(at, out.find('\n', at) - at);
    EXPECT_NE(line.find(" points, p = "), std::string::npos) << line;
    EXPECT_NE(line.find("against the baseline"), std::string::npos) << line;
  }
  EXPECT_NE(out.find("success rate when stopping on predicted failure: "), std::string::npos);
  auto store = Open(P("e.db"));
  const auto models = store->ListModels();
  ASSERT_EQ(models.size(), 2u);
  EXPECT_EQ(models[0].training_size, 8);
  // discriminator-mode trials name their model and carry its prediction
  int with_model = 0;
  for (const auto& row : store->ListTrials({})) {
    const auto t = store->LoadTrial(row.id, false);
    if (t->mode != binpick::storage::TrialMode::kDiscriminator) continue;
    ++with_model;
    ASSERT_TRUE(t->model_id);
    if (t->status == binpick::storage::TrialStatus::kExecuted) {
      bool by_its_model = false;
      for (const auto& p : t->predictions) by_its_model |= p.model_id == *t->model_id;
      EXPECT_TRUE(by_its_model) << "trial " << row.id;
    }
  }
  EXPECT_GE(with_model, 4);
  // training only on the picks no model chose leaves out the test picks
  const CliRun own = Binpick("train " + P("e.db") + " --kind svm --cv 0 --only-training-mode");
  ASSERT_EQ(own.code, 0) << own.err;
  EXPECT_NE(own.out.find("on 18 labelled trials"), std::string::npos) << own.out;
}

TEST_F(ExperimentCliTest, AModelOnFeaturesRecomputedFromTheStoredCloudsTrainsAndPicks) {
  // a model on the paper's features and the counts in the palm's sweep, recomputed from the
  // stored clouds: trained, stored with its feature set, and picking with it
  auto store = Open(P("e.db"));
  const CliRun palm = Binpick("train " + P("e.db") + " --kind svm --cv 0 --features palm");
  ASSERT_EQ(palm.code, 0) << palm.err;
  EXPECT_NE(palm.out.find("on 22 labelled trials"), std::string::npos) << palm.out;
  EXPECT_NE(palm.out.find(" * palm[0] + "), std::string::npos) << palm.out;
  EXPECT_NE(palm.out.find("reads the paper's features and palm"), std::string::npos) << palm.out;
  const auto with_palm = store->ListModels(true);
  ASSERT_EQ(with_palm.size(), 3u);
  const std::string palm_id = std::to_string(with_palm.back().id);
  EXPECT_NE(with_palm.back().params_json.find("\"features\":\"palm\""), std::string::npos)
      << with_palm.back().params_json;
  EXPECT_EQ(binpick::core::DeserializeModel(with_palm.back().bytes)->extra_features(),
            binpick::core::ExtraFeatures::kPalm);
  const CliRun palm_eval = Binpick("evaluate " + P("e.db") + " --model " + palm_id);
  ASSERT_EQ(palm_eval.code, 0) << palm_eval.err;
  EXPECT_NE(palm_eval.out.find("(22 samples)"), std::string::npos) << palm_eval.out;
  const CliRun palm_pick =
      Binpick("pick " + P("e.db") + " --model " + palm_id + " --trials 1 --seed 9");
  ASSERT_EQ(palm_pick.code, 0) << palm_pick.err;
  int palm_trials = 0;
  for (const auto& row : store->ListTrials({})) {
    const auto t = store->LoadTrial(row.id, false);
    if (!t->model_id || std::to_string(*t->model_id) != palm_id) continue;
    ++palm_trials;
    if (t->status != binpick::storage::TrialStatus::kExecuted) continue;
    bool predicted = false;
    for (const auto& p : t->predictions) predicted |= std::to_string(p.model_id) == palm_id;
    EXPECT_TRUE(predicted) << "trial " << row.id;
  }
  EXPECT_EQ(palm_trials, 1);
  // a set that replaces the histogram cannot feed a model; a CSV has no clouds to recompute from
  EXPECT_EQ(Binpick("train " + P("e.db") + " --kind rf --features per-finger").code, 2);
  const CliRun csv_palm = Binpick("train --kind svm --data " + P("x.csv") + " --out " + P("x.bpm") +
                                  " --features palm");
  EXPECT_EQ(csv_palm.code, 2);
  EXPECT_NE(csv_palm.err.find("--features"), std::string::npos) << csv_palm.err;
}

TEST_F(ExperimentCliTest, PickUsesAStoredModelChoosingByIndexOrByScore) {
  fs::copy_file(P("e.db"), P("baseline.db"));  // the baseline below, copied while e.db is closed
  auto store = Open(P("e.db"));
  const std::string id = std::to_string(store->ListModels()[0].id);
  // the experiment's own training-mode picks serve as the baseline to compare with
  int baseline_picks = 0, baseline_successes = 0;
  int64_t before = 0;
  {
    auto b = Open(P("baseline.db"));
    for (const auto& p : b->ListPicks()) {
      if (p.mode != binpick::storage::TrialMode::kTraining) continue;
      ++baseline_picks;
      baseline_successes += p.outcome == binpick::storage::Outcome::kSuccess;
    }
    before = b->TrialCount();
  }
  ASSERT_GT(baseline_picks, 0);
  const CliRun pick =
      Binpick("pick " + P("e.db") + " --model " + id +
              " --trials 2 --seed 9 --stop-on-predicted-failure --baseline " + P("baseline.db"));
  ASSERT_EQ(pick.code, 0) << pick.err;
  EXPECT_NE(pick.out.find("pick with model " + id), std::string::npos) << pick.out;
  EXPECT_NE(pick.out.find("choosing by index"), std::string::npos) << pick.out;
  // the goal's rate: picks among the trials with something to pick, with its interval
  std::smatch tally;
  ASSERT_TRUE(std::regex_search(
      pick.out, tally,
      std::regex(
          R"(2 trials, (\d+) picks executed, (\d+) succeeded \([^)]*\), (\d+) found nothing)")))
      << pick.out;
  const int executed = std::stoi(tally[1]), succeeded = std::stoi(tally[2]),
            nothing = std::stoi(tally[3]);
  ASSERT_GT(executed, 0) << pick.out;  // seed 9: both trials find something, so both lines print
  const auto percent = [](int k, int n) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f %% [", 100.0 * k / n);
    return std::string(buf);
  };
  EXPECT_NE(pick.out.find("predicted success in " + percent(executed, 2 - nothing)),
            std::string::npos)
      << pick.out;
  EXPECT_NE(pick.out.find("] of " + std::to_string(2 - nothing) + " trials with something to pick"),
            std::string::npos)
      << pick.out;
  const std::string against = "against the " + std::to_string(baseline_picks) +
                              " training-mode picks of " + P("baseline.db") + " (" +
                              percent(baseline_successes, baseline_picks);
  const size_t at = pick.out.find(against);
  ASSERT_NE(at, std::string::npos) << pick.out;
  const std::string line = pick.out.substr(at, pick.out.find('\n', at) - at);
  char diff[32];
  std::snprintf(diff, sizeof diff, "succeeded): %+.1f points, p = ",
                100.0 * succeeded / executed - 100.0 * baseline_successes / baseline_picks);
  EXPECT_NE(line.find(diff), std::string::npos) << line;
  EXPECT_EQ(Open(P("e.db"))->TrialCount(), before + 2);
  // a baseline that is missing or holds no training-mode picks: one line, exit 1, no pick made
  for (const std::string& b : {P("missing.db"), P("empty.db")}) {
    if (b == P("empty.db")) {
      ASSERT_EQ(Binpick("init " + b).code, 0);
    }
    const CliRun bad_baseline =
        Binpick("pick " + P("e.db") + " --model " + id + " --trials 1 --baseline " + b);
    EXPECT_EQ(bad_baseline.code, 1) << b;
    EXPECT_NE(bad_baseline.err.find(b), std::string::npos) << bad_baseline.err;
    EXPECT_EQ(std::count(bad_baseline.err.begin(), bad_baseline.err.end(), '\n'), 1)
        << bad_baseline.err;
    EXPECT_EQ(Open(P("e.db"))->TrialCount(), before + 2) << b;
  }
  // by score: the tally and each trial say so
  const CliRun by_score =
      Binpick("pick " + P("e.db") + " --model " + id + " --trials 2 --seed 9 --choose-by score");
  ASSERT_EQ(by_score.code, 0) << by_score.err;
  EXPECT_NE(by_score.out.find("choosing by score"), std::string::npos) << by_score.out;
  int by_score_trials = 0;
  for (const auto& row : store->ListTrials({})) {
    const auto t = store->LoadTrial(row.id, false);
    by_score_trials +=
        t->source_detail.find("discriminator mode, choosing by score") != std::string::npos;
  }
  EXPECT_EQ(by_score_trials, 2);
  const CliRun bad_rule =
      Binpick("pick " + P("e.db") + " --model " + id + " --trials 1 --choose-by best");
  EXPECT_EQ(bad_rule.code, 2);
  EXPECT_NE(bad_rule.err.find("--choose-by"), std::string::npos) << bad_rule.err;
  const CliRun bad = Binpick("pick " + P("e.db") + " --model 99 --trials 1");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("99"), std::string::npos) << bad.err;
}

TEST_F(ExperimentCliTest, LearningCurvesOfThePapersFeaturesAndTheSetsBeyondThem) {
  // one row per size that fits, three models
  const CliRun curve = Binpick("learning-curve " + P("e.db") +
                               " --sizes 5,10,1000 --repeats 2 --plot " + P("curves.png"));
  ASSERT_EQ(curve.code, 0) << curve.err;
  // the chart, drawn with no display
  ASSERT_TRUE(fs::exists(P("curves.png")));
  EXPECT_GT(fs::file_size(P("curves.png")), 5000u);
  EXPECT_NE(curve.out.find("| 5 |"), std::string::npos) << curve.out;
  EXPECT_NE(curve.out.find("| 10 |"), std::string::npos) << curve.out;
  EXPECT_EQ(curve.out.find("| 1000 |"), std::string::npos) << curve.out;  // more than the pool
  EXPECT_NE(curve.out.find("RF 10x10 (100-D)"), std::string::npos);
  // the feature sets beyond the paper, on the same held-out picks
  const CliRun beyond =
      Binpick("learning-curve " + P("e.db") + " --sizes 5,10 --repeats 2 --beyond-paper");
  ASSERT_EQ(beyond.code, 0) << beyond.err;
  for (const char* column : {"RF fitted-bins (25-D)", "RF per-finger (50-D)",
                             "RF along-width (30-D)", "RF below-tips (27-D)", "RF palm (26-D)"}) {
    EXPECT_NE(beyond.out.find(column), std::string::npos) << column << "\n" << beyond.out;
  }
  EXPECT_EQ(curve.out.find("fitted-bins"), std::string::npos);  // not without the flag
  // the rows' first columns agree with the run without the flag: same draws, same picks
  const auto row = [](const std::string& out, const std::string& head) {
    const size_t at = out.find(head);
    return at == std::string::npos ? std::string() : out.substr(at, out.find('\n', at) - at);
  };
  EXPECT_EQ(row(beyond.out, "| 5 |").substr(0, row(curve.out, "| 5 |").size()),
            row(curve.out, "| 5 |"));
  EXPECT_EQ(Binpick("learning-curve " + P("e.db") + " --part-type flanged_shaft").code, 1);
}

// Runs binpick with `args`, sends SIGINT once `store` holds a trial, and returns the exit code
// (-1 when it did not exit normally).
int RunAndInterrupt(const std::vector<std::string>& args, const std::string& store) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(BINPICK_EXE)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(BINPICK_EXE, argv.data());
    ::_exit(127);
  }
  // wait for the first trial to land, then interrupt
  for (int i = 0; i < 1200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    auto s = Store::Open(store, Store::Mode::kOpenExisting);
    if (s && s.value()->TrialCount() >= 1) break;
  }
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(PickCliTest, CtrlCEndsAfterTheCurrentTrialWithNothingLost) {
  const std::string store = P("c.db");
  EXPECT_EQ(RunAndInterrupt({"collect", store, "--trials", "100", "--seed", "4"}, store), 0);
  auto s = Open(store);
  EXPECT_GE(s->TrialCount(), 1);
  EXPECT_LT(s->TrialCount(), 100);
  EXPECT_TRUE(s->CheckIntegrity()) << s->CheckIntegrity().error();
}

TEST_F(PickCliTest, CtrlCEndsTheExperimentAndTheDemoNotJustTheirCurrentPhase) {
  // interrupted in the baseline, the experiment collects no training set and trains no model
  const std::string store = P("x.db");
  EXPECT_EQ(RunAndInterrupt({"experiment", store, "--seed", "2"}, store), 0);
  {
    auto s = Open(store);
    EXPECT_GE(s->TrialCount(), 1);
    EXPECT_LT(s->TrialCount(), 20);
    EXPECT_TRUE(s->ListModels().empty());
    EXPECT_TRUE(s->CheckIntegrity()) << s->CheckIntegrity().error();
  }
  // the demo interrupted in its training picks makes no held-out picks and trains nothing;
  // what an earlier run left in the folder is gone rather than passed off as this run's
  fs::create_directories(P("demo"));
  for (const char* old : {"held-out.db", "rf.bpm", "train.csv"}) {
    std::ofstream(P(std::string("demo/") + old)) << "an earlier run's";
  }
  const std::string demo = P("demo/store.db");
  EXPECT_EQ(
      RunAndInterrupt({"demo", "--out", P("demo"), "--trials", "100", "--test-trials", "5"}, demo),
      0);
  auto s = Open(demo);
  EXPECT_GE(s->TrialCount(), 1);
  EXPECT_TRUE(s->ListModels().empty());
  EXPECT_TRUE(s->CheckIntegrity()) << s->CheckIntegrity().error();
  for (const char* gone : {"held-out.db", "rf.bpm", "svm.bpm", "train.csv"}) {
    EXPECT_FALSE(fs::exists(P(std::string("demo/") + gone))) << gone;
  }
}

TEST_F(PickCliTest, BadArgumentsAreClearErrors) {
  EXPECT_EQ(Binpick("collect").code, 2);  // the store is required
  EXPECT_EQ(Binpick("collect " + P("z.db") + " --trials 0").code, 2);
  const CliRun part = Binpick("collect " + P("z.db") + " --trials 1 --part-type gear");
  EXPECT_EQ(part.code, 1);
  EXPECT_NE(part.err.find("gear"), std::string::npos) << part.err;
  EXPECT_FALSE(fs::exists(P("z.db")));  // nothing written for bad input
  for (const char* cmd : {"collect", "pick", "experiment", "demo"}) {
    const std::string target = std::string(cmd) == "demo" ? " --out " + P("zd") : " " + P("z.db");
    const CliRun w = Binpick(std::string(cmd) + target + " --workers 0");
    EXPECT_EQ(w.code, 2) << cmd;
    EXPECT_NE(w.err.find("--workers"), std::string::npos) << cmd << ": " << w.err;
  }
  for (const char* cmd : {"collect", "pick", "experiment"}) {
    for (const char* option : {"--arm-force-limit", "--collision-stop"}) {
      const CliRun f = Binpick(std::string(cmd) + " " + P("z.db") + " " + option + " -1");
      EXPECT_EQ(f.code, 2) << cmd << " " << option;
      EXPECT_NE(f.err.find(std::string(option) + ": must be a force >= 0 N (0: none), got -1"),
                std::string::npos)
          << f.err;
    }
  }
  EXPECT_FALSE(fs::exists(P("z.db")));
  EXPECT_FALSE(fs::exists(P("zd")));
}

// Piles are the unit of parallel work and the writer stores them in order: the same seed gives
// the same trials, field for field, whatever the number of workers; a run that ends mid-pile
// drops the trials its workers made beyond it.
TEST_F(PickCliTest, TheSameTrialsWithOneAndTwoWorkers) {
  std::vector<std::unique_ptr<Store>> stores;
  for (const char* w : {"1", "2"}) {
    const std::string path = P(std::string("w") + w + ".db");
    const CliRun r = Binpick("collect " + path + " --trials 9 --seed 16 --workers " + w);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("9 trials"), std::string::npos) << r.out;
    stores.push_back(Open(path));
  }
  ASSERT_EQ(stores[0]->TrialCount(), 9);
  ASSERT_EQ(stores[1]->TrialCount(), 9);
  int executed = 0;
  std::set<int64_t> piles;
  for (int64_t id = 1; id <= 9; ++id) {
    const auto a = stores[0]->LoadTrial(id), b = stores[1]->LoadTrial(id);
    ASSERT_TRUE(a && b) << id;
    piles.insert(*a->pile_seed);
    EXPECT_EQ(a->pile_seed, b->pile_seed) << id;
    EXPECT_EQ(a->pile_pick, b->pile_pick) << id;
    EXPECT_EQ(a->status, b->status) << id;
    EXPECT_EQ(a->outcome, b->outcome) << id;
    EXPECT_EQ(a->chosen_candidate, b->chosen_candidate) << id;
    EXPECT_EQ(a->candidates.size(), b->candidates.size()) << id;
    EXPECT_EQ(a->poses.size(), b->poses.size()) << id;
    EXPECT_EQ(a->contacts.size(), b->contacts.size()) << id;
    EXPECT_EQ(a->pick.result, b->pick.result) << id;
    EXPECT_EQ(a->pick.cause, b->pick.cause) << id;
    EXPECT_EQ(a->pick.target_push, b->pick.target_push) << id;  // bit for bit
    ASSERT_EQ(a->executed_grasp.has_value(), b->executed_grasp.has_value()) << id;
    if (a->executed_grasp) {
      EXPECT_TRUE(a->executed_grasp->X_WG.isApprox(b->executed_grasp->X_WG, 0)) << id;
    }
    executed += a->status == binpick::storage::TrialStatus::kExecuted;
  }
  EXPECT_GE(executed, 3);
  EXPECT_GE(piles.size(), 2u);  // more than one pile, so both workers had work
}

}  // namespace
