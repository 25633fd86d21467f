// binpick collect / pick / experiment: the live picking pipeline on the simulated cell, every
// trial into a store (paper III and VI).
#include <unistd.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/recording_cell.h"
#include "app/workflows/stores.h"
#include "app/workflows/training.h"
#include "app/workflows/trial_runner.h"
#include "core/evaluation.h"

namespace binpick::app {
namespace {

// After Ctrl-C: what the run kept.
void PrintInterrupted(const Tally& t) {
  if (t.interrupted)
    std::cerr << "\ninterrupted: " << t.trials << " trials written, nothing lost\n";
}

struct RunOptions {
  std::string store;
  std::string part = "l_bracket";
  int trials = 20;
  uint64_t seed = 1;
  bool fresh_pile = false;
  int64_t model = 0;
  bool stop_on_predicted_failure = false;
  std::string choose_by = "index";
  Perception perception = kDefaultPerception;
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;
  int workers = DefaultWorkers();
  ArmLimits arm;
  std::string job;  // collect --job: piles claimed through the store, shared with other collectors
  int piles = 0;
  double claim_timeout = 60;
  bool trials_given = false;
  std::string cell;      // empty: the simulated cell in process
  std::string record;    // collect --record DIR: what the cell says, into DIR
  std::string baseline;  // pick --baseline B: compare with B's training-mode picks
};

// The training-mode picks of a baseline store: executed, and of them successful.
struct BaselineCount {
  int picks = 0, successes = 0;
};

BaselineCount CountBaseline(const std::string& location) {
  auto store = OpenStore(location);
  BaselineCount c;
  for (const storage::PickSummary& p : store->ListPicks()) {
    if (p.mode != storage::TrialMode::kTraining) continue;
    ++c.picks;
    c.successes += p.outcome == storage::Outcome::kSuccess;
  }
  if (c.picks == 0) {
    throw std::invalid_argument("--baseline " + storage::ShownLocation(location) +
                                " holds no training-mode picks to compare with");
  }
  return c;
}

// collect --job NAME --piles P: this process's share of a job many collectors run at once
void RunCollectJob(const RunOptions& o) {
  if (o.trials_given)
    throw std::invalid_argument("--trials with --job: a job is as long as its --piles");
  if (o.piles < 1) throw std::invalid_argument("--job " + o.job + " needs --piles P (at least 1)");
  PickCrew crew(o.part, o.perception, o.workers, o.arm, o.cell);
  auto store = OpenOrCreateStore(o.store);
  crew.Begin(*store, o.seed);
  PickMode mode;
  mode.fresh_pile = o.fresh_pile;
  mode.outcome_sensor = o.outcome_sensor;
  // what makes a pile's trials: every collector of the job agrees on it
  const nlohmann::ordered_json settings = {
      {"mode", "training"},
      {"part", crew.rig().info.part},
      {"perception", std::string(PerceptionName(o.perception))},
      {"outcome_sensor", std::string(core::kOutcomeSensorNames.Name(o.outcome_sensor))},
      {"seed", o.seed},
      {"fresh_pile", o.fresh_pile},
      {"arm_force_limit", o.arm.force_limit},
      {"collision_stop", o.arm.collision_stop},
      {"cell", o.cell}};
  char host[256] = "";
  ::gethostname(host, sizeof host - 1);
  JobSpec job{o.job, o.piles, settings.dump(), o.claim_timeout,
              std::string(host) + ":" + std::to_string(::getpid())};
  const InterruptToken interrupt;
  const JobTally j = crew.RunJob(mode, job, TerminalControl(interrupt, "collect job " + o.job));
  if (j.tally.interrupted) {
    std::cerr << "\ninterrupted: " << j.piles_written
              << " piles written whole, the others given back to the job\n";
  }
  std::cout << TallyText(j.tally, "collect (training mode, job " + o.job + ", " + job.worker +
                                      ") into " + storage::ShownLocation(o.store));
  std::cout << "  job " << o.job << ": " << j.status.done << " of " << j.status.piles
            << " piles done (" << j.status.trials << " trials), " << j.status.claimed
            << " claimed, " << j.status.pending << " pending; this collector wrote "
            << j.piles_written << " piles";
  if (j.lost_claims > 0) std::cout << ", lost " << j.lost_claims << " claims that lapsed";
  if (j.status.reclaimed > 0)
    std::cout << "; " << j.status.reclaimed << " piles were picked again after a collector stopped";
  std::cout << "\n";
}

void RunCollect(const RunOptions& o) {
  if (!o.job.empty()) {
    if (!o.record.empty())
      throw std::invalid_argument("--record with --job: record a plain collect");
    return RunCollectJob(o);
  }
  if (!o.record.empty() && o.workers != 1) {
    throw std::invalid_argument("--record with --workers " + std::to_string(o.workers) +
                                ": a recording is of one cell; use --workers 1");
  }
  PickCrew crew(o.part, o.perception, o.workers, o.arm, o.cell);
  if (!o.record.empty()) {
    crew.rig().cell = std::make_unique<RecordingCell>(std::move(crew.rig().cell), o.record);
    crew.set_lockstep(true);  // the recording holds the trials stored, no more
  }
  auto store = OpenOrCreateStore(o.store);
  crew.Begin(*store, o.seed);
  PickMode mode;
  mode.fresh_pile = o.fresh_pile;
  mode.outcome_sensor = o.outcome_sensor;
  const InterruptToken interrupt;
  const Tally t =
      crew.Run(mode, o.trials, RunCount::kTrials, TerminalControl(interrupt, "collect"));
  PrintInterrupted(t);
  std::cout << TallyText(t, "collect (training mode) into " + storage::ShownLocation(o.store));
}

void RunPick(const RunOptions& o) {
  // the baseline is read first: a bad one costs no picks
  const BaselineCount baseline = o.baseline.empty() ? BaselineCount{} : CountBaseline(o.baseline);
  auto store = OpenStore(o.store);
  const std::unique_ptr<core::Discriminator> model = LoadStoredModel(*store, o.model);
  PickCrew crew(o.part, o.perception, o.workers, o.arm, o.cell);
  crew.Begin(*store, o.seed);
  PickMode mode;
  mode.training = false;
  mode.discriminator = model.get();
  mode.model_id = o.model;
  mode.stop_on_predicted_failure = o.stop_on_predicted_failure;
  mode.rule = core::ParseChoiceRule(o.choose_by);
  mode.fresh_pile = o.fresh_pile;
  mode.outcome_sensor = o.outcome_sensor;
  const InterruptToken interrupt;
  const Tally t = crew.Run(mode, o.trials, RunCount::kTrials, TerminalControl(interrupt, "pick"));
  PrintInterrupted(t);
  std::ostringstream what;
  what << "pick with model " << o.model << " (" << core::ModelKindName(model->kind())
       << ", decision threshold " << model->threshold() << ", choosing by " << o.choose_by
       << ") into " << storage::ShownLocation(o.store);
  std::cout << TallyText(t, what.str());
  std::cout << "  predictions of the executed grasps against their outcomes:\n"
            << FormatConfusion(t.confusion, "    ");
  if (o.stop_on_predicted_failure) {
    // the goal's predicted-success rate: trials picked among those with something to pick
    std::cout << "  predicted success in " << RateText(t.executed, t.trials - t.nothing)
              << " trials with something to pick\n";
  }
  if (baseline.picks > 0) {
    std::cout << "  against the " << baseline.picks << " training-mode picks of "
              << storage::ShownLocation(o.baseline) << " ("
              << RateText(baseline.successes, baseline.picks) << " succeeded): "
              << (t.executed > 0
                      ? DifferenceText(t.successes, t.executed, baseline.successes, baseline.picks)
                      : std::string("no pick executed"))
              << "\n";
  }
}

struct ExperimentOptions {
  std::string store;
  std::string part = "l_bracket";
  uint64_t seed = 1;
  int baseline = 20, svm_train = 50, rf_train = 98, test = 50;
  int scale = 1;
  Perception perception = kDefaultPerception;
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;
  int workers = DefaultWorkers();
  ArmLimits arm;
  std::string cell;
};

void RunExperiment(ExperimentOptions o) {
  for (int* phase : {&o.baseline, &o.svm_train, &o.rf_train, &o.test}) {
    if (*phase > std::numeric_limits<int>::max() / o.scale) {
      throw std::invalid_argument("--scale " + std::to_string(o.scale) + " makes a phase of " +
                                  std::to_string(*phase) + " picks too large");
    }
    *phase *= o.scale;
  }
  PickCrew crew(o.part, o.perception, o.workers, o.arm, o.cell);
  auto store = OpenOrCreateStore(o.store);
  crew.Begin(*store, o.seed);
  std::cout << "binpick experiment: paper VI on the " << crew.rig().info.name << " ("
            << crew.rig().info.part << ", seed " << o.seed << "); counts are executed picks";
  if (o.scale > 1) std::cout << ", every phase " << o.scale << " times the paper's size";
  std::cout << "\n";
  // Ctrl-C ends the phase after its current trial, and the experiment with it
  auto stopped = [&](const Tally& t, const std::string& phase) {
    if (t.interrupted) {
      std::cout << "experiment interrupted during the " << phase << "; its trials so far are in "
                << storage::ShownLocation(o.store) << ", no later phase was run\n";
    }
    return t.interrupted;
  };
  const InterruptToken interrupt;
  auto run = [&](const PickMode& mode, int n, const std::string& what) {
    const Tally t = crew.Run(mode, n, RunCount::kPicks, TerminalControl(interrupt, what));
    PrintInterrupted(t);
    return t;
  };
  PickMode training;
  training.outcome_sensor = o.outcome_sensor;
  const Tally baseline = run(training, o.baseline, "baseline");
  std::cout << TallyText(baseline, "baseline without discriminator");
  if (stopped(baseline, "baseline")) return;
  const Tally svm_set = run(training, o.svm_train, "SVM training set");
  std::cout << TallyText(svm_set, "SVM training set (training mode)");
  if (stopped(svm_set, "SVM training set")) return;
  const Tally rf_set = run(training, o.rf_train, "RF training set");
  std::cout << TallyText(rf_set, "RF training set (training mode)");
  if (stopped(rf_set, "RF training set")) return;
  TrainingParams params;
  params.seed = o.seed;
  const char* names[2] = {"I (linear SVM)", "II (random forest)"};
  int table = 0;
  std::vector<std::pair<std::string, Tally>> tests;
  for (const auto& [kind, set] : {std::pair{core::ModelKind::kLinearSvm, &svm_set},
                                  std::pair{core::ModelKind::kRandomForest, &rf_set}}) {
    const StoredTraining trained = TrainIntoStore(*store, kind, params, 5, set->executed_ids);
    const auto [pos, neg] = trained.data_counts;
    std::cout << "\n"
              << core::ModelKindName(kind) << " model " << trained.model_id << " trained on "
              << pos + neg << " picks (" << pos << " success, " << neg << " failure)\n";
    PickMode mode;
    mode.training = false;
    mode.discriminator = trained.trained.model.get();
    mode.model_id = trained.model_id;
    mode.outcome_sensor = o.outcome_sensor;
    const Tally test = run(mode, o.test, std::string(core::ModelKindName(kind)) + " test picks");
    std::cout << TallyText(test, "test picks with the " + std::string(core::ModelKindName(kind)));
    if (stopped(test, std::string(core::ModelKindName(kind)) + " test picks")) return;
    std::cout << "Table " << names[table++] << ": picking experiment, success/failure identified "
              << "by the model\n"
              << FormatConfusion(test.confusion, "  ");
    tests.emplace_back(std::string(core::ModelKindName(kind)), test);
  }
  std::cout << "\npicking success (Wilson 95 % intervals; the difference by the two-proportion "
               "z-test):\n  baseline without discriminator: "
            << RateText(baseline.successes, baseline.executed) << "\n";
  for (const auto& [name, test] : tests) {
    std::cout << "  with the " << name << ": " << RateText(test.successes, test.executed) << ", "
              << DifferenceText(test.successes, test.executed, baseline.successes,
                                baseline.executed)
              << " against the baseline\n";
  }
}

constexpr const char* kWorkersHelp =
    "Piles picked in parallel, each on its own simulated cell; what is stored depends on --seed "
    "only, not on this";

void AddRunOptions(CLI::App* c, RunOptions& o) {
  c->add_option("store", o.store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  c->add_option("--trials", o.trials, "Trials (each recorded, executed or not)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--seed", o.seed, "Seed of the piles")->capture_default_str();
  c->add_option("--part-type", o.part, "Part of the piles (assets/parts)")->capture_default_str();
  AddPerceptionOption(c, o.perception);
  AddOutcomeSensorOption(c, o.outcome_sensor);
  AddArmOptions(c, o.arm);
  AddWorkersOption(c, o.workers, kWorkersHelp);
  AddCellOption(c, o.cell);
  c->add_flag("--fresh-pile", o.fresh_pile,
              "A new pile for every trial (default: pick each pile until the bin is empty)");
}

}  // namespace

void RegisterPickCommands(CLI::App& app) {
  auto c = std::make_shared<RunOptions>();
  CLI::App* collect = app.add_subcommand(
      "collect",
      "Training-mode picks (paper IV-B: no discriminator, choice by stability index) on the "
      "simulated cell through the live pipeline, every trial into STORE (created if missing)");
  AddRunOptions(collect, *c);
  collect->add_option("--job", c->job,
                      "Share a job with other collectors on this store (other processes or "
                      "machines, PostgreSQL or SQLite): its --piles piles of --seed are claimed "
                      "through the store, each done once, each written whole "
                      "(docs/storage.md#many-writers)");
  collect->add_option("--piles", c->piles, "With --job: the job's piles (0 to P - 1 of --seed)")
      ->check(CLI::PositiveNumber);
  collect->add_option("--record", c->record,
                      "Also write what the cell says (its description, every depth frame as a "
                      "16-bit PNG, every outcome as JSON) into this folder, which "
                      "app/cell_rpc/python/recorded_cell.py serves back (docs/robot-cell.md); "
                      "one worker");
  collect
      ->add_option("--claim-timeout", c->claim_timeout,
                   "With --job: a pile claimed by a collector that stopped renewing its claim "
                   "(killed, disconnected) is picked again after this many seconds")
      ->check(CLI::Range(1.0, 86400.0))
      ->capture_default_str();
  collect->callback([c, collect] {
    ResolveCellOptions(collect, c->cell, c->workers, c->part);
    if (!c->record.empty() && collect->count("--workers") == 0) c->workers = 1;
    c->trials_given = collect->count("--trials") > 0;
    RunCollect(*c);
  });

  auto p = std::make_shared<RunOptions>();
  CLI::App* pick = app.add_subcommand(
      "pick",
      "Discriminator-mode picks with a stored model; each trial records the model and its "
      "prediction");
  AddRunOptions(pick, *p);
  pick->add_option("--model", p->model, "Model id in STORE (binpick models STORE)")->required();
  pick->add_flag("--stop-on-predicted-failure", p->stop_on_predicted_failure,
                 "Record a trial whose best candidate is predicted to fail as skipped instead of "
                 "executing it");
  pick->add_option("--baseline", p->baseline,
                   "A store of training-mode picks on the same piles (collect with the same "
                   "--seed and --trials): their success rate against this run's, with the "
                   "two-proportion test");
  pick->add_option("--choose-by", p->choose_by,
                   "Among the candidates predicted to succeed: index, the paper's (the first "
                   "subset by stability with any, then the highest I = -(sum h + sum d)); score, "
                   "the highest prediction score over every subset (docs/learning.md)")
      ->check(CLI::IsMember({"index", "score"}))
      ->capture_default_str();
  pick->callback([p, pick] {
    ResolveCellOptions(pick, p->cell, p->workers, p->part);
    RunPick(*p);
  });

  auto e = std::make_shared<ExperimentOptions>();
  CLI::App* experiment = app.add_subcommand(
      "experiment",
      "Paper VI on the simulated cell: a baseline without discriminator, training sets for the "
      "SVM and the random forest, test picks with each; prints Tables I and II");
  experiment
      ->add_option("store", e->store,
                   "Store: a file or a postgresql:// URL (created if missing or empty)")
      ->required();
  experiment->add_option("--seed", e->seed, "Seed")->capture_default_str();
  experiment->add_option("--part-type", e->part, "Part of the piles")->capture_default_str();
  AddPerceptionOption(experiment, e->perception);
  AddOutcomeSensorOption(experiment, e->outcome_sensor);
  AddArmOptions(experiment, e->arm);
  AddWorkersOption(experiment, e->workers, kWorkersHelp);
  AddCellOption(experiment, e->cell);
  experiment->add_option("--baseline", e->baseline, "Baseline picks")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  experiment->add_option("--svm-train", e->svm_train, "SVM training picks")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  experiment->add_option("--rf-train", e->rf_train, "RF training picks")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  experiment->add_option("--test", e->test, "Test picks per model")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  experiment
      ->add_option("--scale", e->scale,
                   "Multiply every phase's size (baseline, both training sets, test picks)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  experiment->callback([e, experiment] {
    ResolveCellOptions(experiment, e->cell, e->workers, e->part);
    RunExperiment(*e);
  });
}

}  // namespace binpick::app
