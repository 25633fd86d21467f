#include "app/pick_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/progress.h"
#include "storage/file_io.h"

namespace binpick::app {
namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void OnInterrupt(int) {
  g_interrupted = true;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
}

// Ctrl-C ends the run after the current trial while one of these lives.
class InterruptAfterTrial {
 public:
  InterruptAfterTrial() {
    g_interrupted = false;
    previous_ = std::signal(SIGINT, OnInterrupt);
  }
  ~InterruptAfterTrial() { std::signal(SIGINT, previous_); }
  bool interrupted() const { return g_interrupted; }

 private:
  void (*previous_)(int) = SIG_DFL;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

// Reads the part and its grasp database and builds the cell and the pipeline: everything that
// can fail on bad input, before any store is touched.
Rig MakeRig(const std::string& part, const std::string& perception) {
  Rig rig;
  rig.config = DefaultCellConfig(part, 9);
  rig.db = LoadGraspDatabase(part);
  auto mesh =
      storage::ReadBinaryFile(PartFile(part).parent_path() / (rig.config.part.name + ".stl"));
  if (!mesh) throw std::runtime_error(mesh.error());
  rig.mesh = std::move(mesh).value();
  rig.cell = MakeCell(rig.config);
  rig.pipeline = std::make_unique<core::PickingPipeline>(
      SimPipelineConfig(*rig.cell, rig.db.grasps, perception == "frame"));
  return rig;
}

// The part (once per store) and the gripper rows of the run.
void AddToStore(Rig& rig, storage::Store& store) {
  if (auto found = store.FindPart(rig.config.part.name)) {
    rig.part_id = *found;
  } else {
    rig.part_id = store.AddPart(rig.config.part.name, "stl", rig.mesh);
    store.SetGraspDatabase(rig.part_id, rig.db.grasps);
  }
  rig.gripper_id = store.AddGripper(rig.config.gripper);
}

// Writes the trial with its chooser's verdict (the model's prediction of the executed grasp);
// returns its id. The one write of collect, pick, experiment and the GUI's Run panel.
int64_t StoreTrial(storage::Store& store, const PickTrial& trial) {
  const int64_t id = store.AddTrial(trial.record);
  for (const storage::PredictionRecord& p : trial.record.predictions)
    store.AddPredictions(p.model_id, {{id, p.prediction}});
  return id;
}

// Runs until `executed` picks were executed (or `trials` trials, whichever `count_executed`
// says), Ctrl-C, or done.
Tally RunTrials(storage::Store& store, PickTrialRunner& runner, const PickMode& mode, int n,
                bool count_executed, const std::string& what,
                const std::function<void(const PickTrial&, int64_t)>& on_trial) {
  Tally t;
  Progress progress(what, n);
  InterruptAfterTrial interrupt;
  const auto start = std::chrono::steady_clock::now();
  while ((count_executed ? t.executed : t.trials) < n && !interrupt.interrupted()) {
    // a bound on trials that execute nothing, so a pile the pipeline cannot read ends the run
    if (t.trials >= 20 * n + 20) break;
    PickTrial trial = runner.Next(mode);
    const int64_t id = StoreTrial(store, trial);
    if (on_trial) on_trial(trial, id);
    ++t.trials;
    for (const auto& [stage, s] : trial.record.timings) t.timings[stage].push_back(s);
    t.candidates.push_back(static_cast<double>(trial.record.candidates.size()));
    t.accepted_poses.push_back(static_cast<double>(
        std::count_if(trial.record.poses.begin(), trial.record.poses.end(),
                      [](const storage::PartPoseRecord& p) { return p.accepted; })));
    if (trial.record.status == storage::TrialStatus::kNothingToPick) ++t.nothing;
    if (trial.record.status == storage::TrialStatus::kSkipped) ++t.skipped;
    if (trial.executed) {
      ++t.executed;
      t.successes += trial.success;
      t.executed_ids.push_back(id);
      if (!trial.record.predictions.empty()) {
        t.confusion.Add(trial.success ? 1 : -1,
                        trial.record.predictions.front().prediction.success ? 1 : -1);
      }
    }
    std::ostringstream tally;
    tally << t.successes << " of " << t.executed << " picks succeeded";
    progress.Step(count_executed ? t.executed : t.trials, tally.str());
  }
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  t.interrupted = interrupt.interrupted();
  if (t.interrupted) {
    std::cerr << "\ninterrupted: " << t.trials << " trials written, nothing lost\n";
  }
  return t;
}

void PrintTally(const Tally& t, const std::string& what) {
  std::cout << what << ": " << t.trials << " trials, " << t.executed << " picks executed, "
            << t.successes << " succeeded ("
            << Percent(t.executed > 0 ? std::optional<double>(double(t.successes) / t.executed)
                                      : std::nullopt)
            << "), " << t.nothing << " found nothing to pick, " << t.skipped << " skipped; "
            << std::fixed << std::setprecision(1) << t.seconds << " s (" << std::setprecision(0)
            << (t.seconds > 0 ? 3600 * t.trials / t.seconds : 0) << " trials/hour)\n";
  std::cout << "  median per trial: " << Median(t.accepted_poses) << " accepted poses, "
            << Median(t.candidates) << " candidates; stage times:";
  for (const char* stage : {"segment", "pose", "candidates", "select", "decide", "execute"}) {
    const auto it = t.timings.find(stage);
    if (it == t.timings.end()) continue;
    std::cout << " " << stage << " " << std::setprecision(3) << Median(it->second) << " s";
  }
  std::cout << "\n";
}

}  // namespace binpick::app
