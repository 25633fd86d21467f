// binpick demo: the main job. Training-mode trials on the simulated cell into a fresh store,
// both discriminators trained on them, their cross-validated and held-out metrics.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/assets.h"
#include "app/workflows/learning.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "core/evaluation.h"
#include "core/file_io.h"
#include "storage/formats.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

struct DemoOptions {
  std::string out = "out/demo";
  std::string part = "l_bracket";
  Perception perception = kDefaultPerception;
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;
  int trials = 200;
  int test_trials = 50;
  uint64_t seed = 1;
  int cv = 5;
  int workers = DefaultWorkers();
  std::string cell;  // empty: the simulated cell in process
};

// `n` executed training-mode picks on fresh piles into `store`, every trial recorded (those
// that found nothing to pick too); the executed ones' features and labels into `table`: the
// sensor's labels for training, the simulator's judgement with `by_truth` (held-out evaluation).
Tally RunPicks(PickCrew& crew, storage::Store& store, uint64_t seed, int n,
               core::OutcomeSensor sensor, bool by_truth, const RunControl& control,
               storage::FeatureTable& table) {
  crew.Begin(store, seed);
  PickMode mode;
  mode.fresh_pile = true;
  mode.outcome_sensor = sensor;
  const Tally t =
      crew.Run(mode, n, RunCount::kPicks, control, [&](const PickTrial& trial, int64_t id) {
        if (!trial.executed || !trial.record.features) return;
        table.rows.push_back(*trial.record.features);
        table.labels.push_back((by_truth ? trial.success : trial.sensed_success) ? 1 : -1);
        table.trial_ids.push_back(id);
      });
  if (t.interrupted)
    std::cerr << "\ninterrupted: " << t.trials << " trials written, nothing lost\n";
  return t;
}

void RunDemo(const DemoOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir = o.out;
  // bad input fails here, before any file is written
  PickCrew crew(o.part, o.perception, o.workers, {}, o.cell);
  fs::create_directories(dir);
  std::cout << "binpick demo: training-mode picks on the " << crew.rig().info.name << " ("
            << crew.rig().info.part << ", " << kPartsPerPile
            << " parts a pile, a fresh pile per trial) through the live pipeline\n"
            << "  (" << PerceptionName(o.perception)
            << " perception: segmentation, CVFH/CRH + ICP pose estimation, candidates, the arm's "
               "IK, features,\n"
            << "  choice by stability index); outcomes come from the physics (docs/robot-cell.md, "
               "docs/perception.md)\n";
  const fs::path store_path = dir / "store.db", held_out_path = dir / "held-out.db";
  const std::unique_ptr<storage::Store> store = OpenOrCreateStore(store_path.string(), true);
  // what an earlier run wrote here would not belong to this run's store
  for (const char* old : {"held-out.db", "held-out.db-wal", "held-out.db-shm", "train.csv",
                          "test.csv", "svm.bpm", "rf.bpm"}) {
    fs::remove(dir / old);
  }

  // Ctrl-C ends the picks after the current trial, and the demo with them
  auto stopped = [&](const Tally& t, const fs::path& into) {
    if (t.interrupted) {
      std::cout << "demo interrupted: the trials so far are in " << into.string()
                << "; no model was trained\n";
    }
    return t.interrupted;
  };
  storage::FeatureTable train, test;
  train.layout = test.layout = core::FeatureLayout::Of(core::FeatureConfig{});
  const InterruptToken interrupt;
  const Tally train_tally = RunPicks(crew, *store, o.seed, o.trials, o.outcome_sensor, false,
                                     TerminalControl(interrupt, "training picks"), train);
  std::cout << TallyText(train_tally, "training picks into " + store_path.string());
  if (stopped(train_tally, store_path)) return;
  if (o.test_trials > 0) {
    const std::unique_ptr<storage::Store> held_out =
        OpenOrCreateStore(held_out_path.string(), true);
    const Tally test_tally =
        RunPicks(crew, *held_out, core::SplitMix64(o.seed) ^ 0x7e57ull, o.test_trials,
                 o.outcome_sensor, true, TerminalControl(interrupt, "held-out picks"), test);
    std::cout << TallyText(test_tally, "held-out picks into " + held_out_path.string());
    if (stopped(test_tally, held_out_path)) return;
  }
  auto count = [](const storage::FeatureTable& t) {
    int pos = 0;
    for (int y : t.labels) pos += y > 0;
    return std::pair{pos, static_cast<int>(t.labels.size()) - pos};
  };
  const auto [tp, tn] = count(train);
  const int tp_train = tp;  // training-mode successes: the baseline
  const auto [sp, sn] = count(test);
  std::cout << "training set: " << train.rows.size() << " picks in " << store_path.string() << " ("
            << tp << " success, " << tn << " failure; " << train_tally.nothing
            << " trials found nothing to pick)\n";
  if (o.test_trials > 0) {
    std::cout << "held-out set: " << test.rows.size() << " picks in " << held_out_path.string()
              << " (" << sp << " success, " << sn
              << " failure by the simulator's judgement, which the models are scored against)\n";
  }
  std::cout << "picking success rate in training mode (stability index only): "
            << RateText(tp, static_cast<int>(train.rows.size())) << "\n";
  auto write = [](const fs::path& p, const std::string& text) {
    if (auto r = core::WriteTextFileAtomic(p, text); !r) throw std::runtime_error(r.error());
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
    if (auto r = core::WriteFileAtomic(model_path, stored.trained.model->Serialize()); !r) {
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
      const core::ConfusionMatrix cm = core::Evaluate(*stored.trained.model, test_set);
      std::cout << "  held-out picks:\n" << FormatConfusion(cm, "    ");
      // what stopping on predicted failure would have done to picking, against training mode
      const int hits = cm.succeeded_identified_success, let = hits + cm.failed_identified_success;
      std::cout << "  picking success if stopping on predicted failure: " << RateText(hits, let)
                << " held-out picks let through, against "
                << RateText(tp_train, static_cast<int>(train.rows.size())) << " in training mode: "
                << DifferenceText(hits, let, tp_train, static_cast<int>(train.rows.size())) << "\n";
    }
    std::cout << "  stored as model " << stored.model_id << " (training set "
              << stored.digest.substr(0, 16) << "...), also written to " << model_path.string()
              << "\n";
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "\nwrote " << dir.string()
            << (o.test_trials > 0 ? "/{store.db,held-out.db,train.csv,test.csv,svm.bpm,rf.bpm} in "
                                  : "/{store.db,train.csv,test.csv,svm.bpm,rf.bpm} in ")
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
  demo->add_option("--trials", d->trials,
                   "Training picks executed (each on a fresh pile; trials that find nothing to "
                   "pick are recorded too)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  AddPerceptionOption(demo, d->perception);
  AddOutcomeSensorOption(demo, d->outcome_sensor);
  demo->add_option("--test-trials", d->test_trials, "Held-out picks executed (into held-out.db)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  demo->add_option("--seed", d->seed, "Seed")->capture_default_str();
  AddWorkersOption(demo, d->workers,
                   "Picks made in parallel, each on its own simulated cell; the stores and models "
                   "depend on --seed only, not on this");
  demo->add_option("--cv", d->cv, "Cross-validation folds")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  AddCellOption(demo, d->cell);
  demo->callback([d, demo] {
    ResolveCellOptions(demo, d->cell, d->workers, d->part);
    RunDemo(*d);
  });
}

}  // namespace binpick::app
