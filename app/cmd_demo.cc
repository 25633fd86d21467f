// binpick demo: the main job. Training-mode trials on the simulated cell into a fresh store,
// both discriminators trained on them, their cross-validated and held-out metrics.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/learning.h"
#include "app/progress.h"
#include "app/sim_trials.h"
#include "app/sim_util.h"
#include "app/store_util.h"
#include "core/evaluation.h"
#include "storage/file_io.h"
#include "storage/formats.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

struct DemoOptions {
  std::string out = "out/demo";
  std::string part = "l_bracket";
  int trials = 200;
  int test_trials = 50;
  uint64_t seed = 1;
  int cv = 5;
};

// runs `n` trials from seeds derived from `seed`; executed trials go to `store` when given and
// into `table` always
void RunTrials(SimTrialRunner& runner, int n, uint64_t seed, const std::string& what,
               storage::Store* store, storage::FeatureTable& table, int* not_executed) {
  Progress progress(what, n);
  int successes = 0, executed = 0;
  for (int i = 0; i < n; ++i) {
    SimTrial t = runner.Run(core::SplitMix64(seed + static_cast<uint64_t>(i)));
    if (t.executed) {
      ++executed;
      successes += t.outcome.success;
      table.rows.push_back(*t.record.features);
      table.labels.push_back(t.outcome.success ? 1 : -1);
      if (store != nullptr) table.trial_ids.push_back(store->AddTrial(t.record));
    } else {
      ++*not_executed;
    }
    std::ostringstream tally;
    tally << successes << " of " << executed << " picks succeeded";
    progress.Step(i + 1, tally.str());
  }
}

void RunDemo(const DemoOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir = o.out;
  fs::create_directories(dir);
  std::cout << "binpick demo: training-mode picks on the simulated MuJoCo cell (" << o.part
            << ", 9 parts a pile, a fresh pile per trial)\n"
            << "  outcomes come from the physics, reachability from the arm's inverse kinematics "
               "and a gripper-bin\n"
            << "  collision check; one stand-in until the pipeline's perception exists: the poses "
               "are the simulator's\n"
            << "  ground truth of the parts at least half visible (docs/robot-cell.md)\n";
  const fs::path store_path = dir / "store.db";
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(store_path.string() + suffix);
  auto opened = storage::Store::Open(store_path, storage::Store::Mode::kCreate);
  if (!opened) throw std::runtime_error(opened.error());
  const std::unique_ptr<storage::Store> store = std::move(opened).value();

  const sim::CellConfig config = DefaultCellConfig(o.part, 9);
  const storage::GraspDatabaseFile db = LoadGraspDatabase(o.part);
  auto mesh_bytes = storage::ReadBinaryFile(PartFile(o.part).parent_path() / (o.part + ".stl"));
  if (!mesh_bytes) throw std::runtime_error(mesh_bytes.error());
  SimTrialSetup setup;
  setup.part_id = store->AddPart(config.part.name, "stl", mesh_bytes.value());
  setup.gripper_id = store->AddGripper(config.gripper);
  store->SetGraspDatabase(*setup.part_id, db.grasps);
  setup.grasps = db.grasps;
  auto cell = MakeCell(config);
  setup.cell = cell.get();
  SimTrialRunner runner(setup);

  storage::FeatureTable train, test;
  train.layout = test.layout = core::FeatureLayout::Of(core::FeatureConfig{});
  int skipped = 0, test_skipped = 0;
  RunTrials(runner, o.trials, o.seed, "training picks", store.get(), train, &skipped);
  RunTrials(runner, o.test_trials, core::SplitMix64(o.seed) ^ 0x7e57ull, "held-out picks", nullptr,
            test, &test_skipped);
  auto count = [](const storage::FeatureTable& t) {
    int pos = 0;
    for (int y : t.labels) pos += y > 0;
    return std::pair{pos, static_cast<int>(t.labels.size()) - pos};
  };
  const auto [tp, tn] = count(train);
  const auto [sp, sn] = count(test);
  std::cout << "training set: " << train.rows.size() << " trials in " << store_path.string() << " ("
            << tp << " success, " << tn << " failure; " << skipped
            << " piles had no reachable candidate)\n"
            << "held-out set: " << test.rows.size() << " trials (" << sp << " success, " << sn
            << " failure), not in the store\n"
            << "picking success rate in training mode (stability index only): "
            << Percent(train.rows.empty() ? std::nullopt
                                          : std::optional<double>(double(tp) / train.rows.size()))
            << "\n";
  auto write = [](const fs::path& p, const std::string& text) {
    if (auto r = storage::WriteTextFileAtomic(p, text); !r) throw std::runtime_error(r.error());
  };
  write(dir / "train.csv", storage::FeatureTableToCsv(train));
  write(dir / "test.csv", storage::FeatureTableToCsv(test));
  if (tp == 0 || tn == 0) {
    std::cout << "\nno models trained: the training picks are all of one outcome; run more "
                 "trials (--trials)\n";
    return;
  }
  TrainingParams params;
  params.seed = o.seed;
  for (const core::ModelKind kind : {core::ModelKind::kLinearSvm, core::ModelKind::kRandomForest}) {
    const StoredTraining stored = TrainIntoStore(*store, kind, params, o.cv);
    const fs::path model_path = dir / (std::string(core::ModelKindName(kind)) + ".bpm");
    if (auto r = storage::WriteFileAtomic(model_path, stored.trained.model->Serialize()); !r) {
      throw std::runtime_error(r.error());
    }
    std::cout << "\n[" << core::ModelKindName(kind) << "] model " << stored.model_id << ": "
              << DescribeModel(*stored.trained.model) << "\n";
    if (stored.trained.cv) {
      std::cout << "  " << stored.trained.cv->folds
                << "-fold cross-validation on the training set:\n"
                << FormatConfusion(stored.trained.cv->pooled, "    ");
    }
    if (!test.rows.empty()) {
      const core::Dataset test_set = core::MakeDataset(kind, test.layout, test.rows, test.labels);
      std::cout << "  held-out picks:\n"
                << FormatConfusion(core::Evaluate(*stored.trained.model, test_set), "    ");
    }
    std::cout << "  stored as model " << stored.model_id << " (training set "
              << stored.digest.substr(0, 16) << "...), also written to " << model_path.string()
              << "\n";
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "\nwrote " << dir.string() << "/{store.db,train.csv,test.csv,svm.bpm,rf.bpm} in "
            << std::fixed << std::setprecision(1) << seconds << " s\n"
            << "try: binpick trials " << store_path.string() << " --label failure\n"
            << "     binpick show " << store_path.string() << " 1\n"
            << "     binpick models " << store_path.string() << "\n";
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto d = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo",
      "The main job: simulated training-mode picks into a store, both discriminators "
      "trained on them, their metrics");
  demo->add_option("--out", d->out, "Output folder")->capture_default_str();
  demo->add_option("--part-type", d->part, "Part of the piles (assets/parts)")
      ->capture_default_str();
  demo->add_option("--trials", d->trials, "Training picks (each on a fresh pile)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  demo->add_option("--test-trials", d->test_trials, "Held-out picks")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  demo->add_option("--seed", d->seed, "Seed")->capture_default_str();
  demo->add_option("--cv", d->cv, "Cross-validation folds")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  demo->callback([d] { RunDemo(*d); });
}

}  // namespace binpick::app
