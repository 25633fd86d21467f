// binpick synth / demo: rule-labelled synthetic scenes (a stand-in for the simulated cell) and
// the main job built on them.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.h"
#include "app/learning.h"
#include "app/store_util.h"
#include "core/synthetic_scenes.h"
#include "core/target_surface.h"
#include "storage/cloud_io.h"
#include "storage/file_io.h"
#include "storage/formats.h"

namespace binpick::app {

namespace {

// progress on stderr, only when it is a terminal
class Progress {
 public:
  Progress(std::string what, int total)
      : what_(std::move(what)), total_(total), tty_(::isatty(2) != 0) {}
  void Step(int done) {
    if (!tty_) return;
    std::fprintf(stderr, "\r%s %d/%d", what_.c_str(), done, total_);
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  std::string what_;
  int total_;
  bool tty_;
};

// the scenes' features and labels; with a store, every scene is also written there as a trial
storage::FeatureTable GenerateTable(const core::GripperModel& gripper, int trials, uint64_t seed,
                                    const std::string& what, core::SyntheticTrial* first = nullptr,
                                    storage::Store* store = nullptr) {
  const core::FeatureExtractor extractor(gripper, core::FeatureConfig{});
  core::Rng rng(seed);
  storage::FeatureTable table;
  table.layout = core::FeatureLayout::Of(extractor.config());
  Progress progress(what, trials);
  for (int i = 0; i < trials; ++i) {
    core::SyntheticTrial trial =
        core::MakeSyntheticTrial(gripper, core::SyntheticSceneConfig{}, rng);
    const core::TargetSurface surface(core::MakeBoxMesh(trial.target.size));
    const core::TargetInstance target{&surface, trial.target.X_WB};
    const core::CloudIndex index(trial.cloud_W);
    table.rows.push_back(extractor.Compute(index, trial.grasp, &target));
    table.labels.push_back(trial.label);
    if (store != nullptr) {
      storage::TrialRecord r;
      r.source = storage::TrialSource::kSynthetic;
      r.source_detail =
          "rule-labelled synthetic scene " + std::to_string(i) + " of seed " + std::to_string(seed);
      r.seed = seed;
      r.cloud = trial.cloud_W;
      r.poses.push_back({std::nullopt, trial.target.X_WB, 0.0, trial.target.X_WB});
      r.executed_grasp = trial.grasp;
      r.features = table.rows.back();
      r.outcome = trial.label > 0 ? storage::Outcome::kSuccess : storage::Outcome::kFailure;
      r.label = storage::LabelOf(r.outcome);
      store->AddTrial(r);
    }
    if (i == 0 && first != nullptr) *first = std::move(trial);
    if ((i + 1) % 25 == 0 || i + 1 == trials) progress.Step(i + 1);
  }
  return table;
}

void Write(const std::filesystem::path& path, const std::string& text) {
  auto r = storage::WriteTextFileAtomic(path, text);
  if (!r) throw std::runtime_error(r.error());
}

void WriteScene(const std::filesystem::path& dir, const core::SyntheticTrial& trial) {
  std::filesystem::create_directories(dir);
  if (auto r = storage::WriteCloudPcd(dir / "cloud.pcd", trial.cloud_W); !r)
    throw std::runtime_error(r.error());
  if (auto r = storage::WriteMeshStl(dir / "target.stl", core::MakeBoxMesh(trial.target.size));
      !r) {
    throw std::runtime_error(r.error());
  }
  Write(dir / "grasps.json", storage::GraspsToJson({trial.grasp}));
  const Eigen::Quaterniond q(trial.target.X_WB.linear());
  const Eigen::Vector3d p = trial.target.X_WB.translation();
  std::ostringstream pose;
  pose.precision(9);
  pose << p.x() << "," << p.y() << "," << p.z() << "," << q.w() << "," << q.x() << "," << q.y()
       << "," << q.z() << "\n";
  Write(dir / "target_pose.txt", pose.str());
}

struct SynthOptions {
  std::string out;
  std::string scene_dir;
  std::string gripper;
  int trials = 300;
  uint64_t seed = 1;
};

void RunSynth(const SynthOptions& o) {
  const core::GripperModel gripper = LoadGripper(o.gripper);
  core::SyntheticTrial first;
  const storage::FeatureTable table = GenerateTable(gripper, o.trials, o.seed, "scenes", &first);
  Write(o.out, storage::FeatureTableToCsv(table));
  int pos = 0;
  for (int y : table.labels) pos += y > 0;
  std::cout << "wrote " << table.rows.size() << " synthetic rule-labelled trials (" << pos
            << " success, " << table.rows.size() - pos << " failure; seed " << o.seed << ") to "
            << o.out << "\n";
  if (!o.scene_dir.empty()) {
    WriteScene(o.scene_dir, first);
    std::cout << "wrote the first scene (cloud.pcd, grasps.json, target.stl, target_pose.txt) to "
              << o.scene_dir << "\n";
  }
}

struct DemoOptions {
  std::string out = "out/demo";
  int train_trials = 300;
  int test_trials = 200;
  uint64_t seed = 1;
  int cv = 5;
};

void RunDemo(const DemoOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const core::GripperModel gripper = LoadGripper("");
  const std::filesystem::path dir = o.out;
  std::filesystem::create_directories(dir);
  std::cout << "binpick demo: synthetic rule-labelled scenes (a stand-in until the simulated cell "
               "exists;\n"
               "the label comes from a documented contact rule, not physics: docs/learning.md)\n";
  // a fresh demo store
  const std::filesystem::path store_path = dir / "store.db";
  for (const char* suffix : {"", "-wal", "-shm"})
    std::filesystem::remove(store_path.string() + suffix);
  auto opened = storage::Store::Open(store_path, storage::Store::Mode::kCreate);
  if (!opened) throw std::runtime_error(opened.error());
  const std::unique_ptr<storage::Store> store = std::move(opened).value();
  core::SyntheticTrial first;
  const storage::FeatureTable train =
      GenerateTable(gripper, o.train_trials, o.seed, "training scenes", &first, store.get());
  const storage::FeatureTable test =
      GenerateTable(gripper, o.test_trials, core::SplitMix64(o.seed), "test scenes");
  Write(dir / "train.csv", storage::FeatureTableToCsv(train));
  Write(dir / "test.csv", storage::FeatureTableToCsv(test));
  WriteScene(dir / "scene0", first);
  auto count = [](const storage::FeatureTable& t) {
    int pos = 0;
    for (int y : t.labels) pos += y > 0;
    return std::pair{pos, static_cast<int>(t.labels.size()) - pos};
  };
  const auto [tp, tn] = count(train);
  const auto [sp, sn] = count(test);
  std::cout << "training set: " << train.rows.size() << " trials in " << store_path.string() << " ("
            << tp << " success, " << tn << " failure), held-out test set: " << test.rows.size()
            << " trials (" << sp << " success, " << sn << " failure)\n";
  TrainingParams params;
  params.seed = o.seed;
  for (const core::ModelKind kind : {core::ModelKind::kLinearSvm, core::ModelKind::kRandomForest}) {
    const core::Dataset test_set = core::MakeDataset(kind, test.layout, test.rows, test.labels);
    const StoredTraining stored = TrainIntoStore(*store, kind, params, o.cv);
    const std::filesystem::path model_path =
        dir / (std::string(core::ModelKindName(kind)) + ".bpm");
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
    std::cout << "  held-out test set:\n"
              << FormatConfusion(core::Evaluate(*stored.trained.model, test_set), "    ");
    std::cout << "  stored as model " << stored.model_id << " (training set "
              << stored.digest.substr(0, 16) << "...), also written to " << model_path.string()
              << "\n";
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "\nwrote " << dir.string()
            << "/{store.db,train.csv,test.csv,svm.bpm,rf.bpm,scene0/} in " << seconds
            << " s\ntry: binpick trials " << store_path.string() << " --predicted failure\n"
            << "     binpick models " << store_path.string() << "\n";
}

}  // namespace

void RegisterSynthCommands(CLI::App& app) {
  auto s = std::make_shared<SynthOptions>();
  CLI::App* synth = app.add_subcommand(
      "synth", "Write a feature CSV of rule-labelled synthetic scenes (stand-in data)");
  synth->add_option("--out", s->out, "Feature CSV to write")->required();
  synth->add_option("--trials", s->trials, "Number of scenes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  synth->add_option("--seed", s->seed, "Seed")->capture_default_str();
  synth->add_option("--gripper", s->gripper, "Gripper JSON (default assets/grippers/hironx.json)");
  synth->add_option("--scene-dir", s->scene_dir,
                    "Also write the first scene's cloud, grasp and target here");
  synth->callback([s] { RunSynth(*s); });

  auto d = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo", "The main job for now: synthetic data, both discriminators, their metrics");
  demo->add_option("--out", d->out, "Output folder")->capture_default_str();
  demo->add_option("--train-trials", d->train_trials, "Training scenes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  demo->add_option("--test-trials", d->test_trials, "Test scenes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  demo->add_option("--seed", d->seed, "Seed")->capture_default_str();
  demo->add_option("--cv", d->cv, "Cross-validation folds")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  demo->callback([d] { RunDemo(*d); });
}

}  // namespace binpick::app
