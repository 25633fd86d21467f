// binpick synth: rule-labelled synthetic scenes (a stand-in with a known rule, docs/learning.md).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/learning.h"
#include "app/workflows/stores.h"
#include "core/file_io.h"
#include "core/synthetic_scenes.h"
#include "core/target_surface.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"

namespace binpick::app {

namespace {

// the scenes' features and labels
storage::FeatureTable GenerateTable(const core::GripperModel& gripper, int trials, uint64_t seed,
                                    const std::string& what, core::SyntheticTrial* first) {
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
    if (i == 0 && first != nullptr) *first = std::move(trial);
    if ((i + 1) % 25 == 0 || i + 1 == trials) progress.Step(i + 1);
  }
  return table;
}

void Write(const std::filesystem::path& path, const std::string& text) {
  auto r = core::WriteTextFileAtomic(path, text);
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
}

}  // namespace binpick::app
