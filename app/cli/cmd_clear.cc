// binpick clear / bins: bins picked until they are empty or nothing is left to pick, at a real
// cell's pace (docs/robot-cell.md#emptying-a-bin, docs/cli.md).
#include <iostream>
#include <memory>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/bins.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/stores.h"
#include "app/workflows/trial_runner.h"

namespace binpick::app {
namespace {

struct ClearOptions {
  std::string store;
  int bins = 10;
  int64_t model = 0;  // 0: training mode
  uint64_t seed = 1;
  std::string part = "l_bracket";
  std::string choose_by = "index";
  Perception perception = kDefaultPerception;
  core::OutcomeSensor outcome_sensor = core::kDefaultOutcomeSensor;
  int workers = DefaultWorkers();
  ArmLimits arm;
  std::string cell;
  bool incremental = false;
};

// A store that holds trials of another part type is refused before anything is written.
void CheckPartType(const storage::Store& store, const std::string& part) {
  if (part.empty() || store.TrialCount() == 0 || store.FindPart(part)) return;
  std::string held;
  for (const auto& [id, name] : store.Parts()) held += (held.empty() ? "" : ", ") + name;
  throw std::invalid_argument(storage::ShownLocation(store.path().string()) + " holds trials of " +
                              (held.empty() ? "another part" : held) + ", not of --part-type " +
                              part + ": clear into a store of that part, or a new one");
}

void RunClear(const ClearOptions& o) {
  if (o.bins < 1) {
    throw std::invalid_argument("--bins " + std::to_string(o.bins) + ": must be at least 1");
  }
  // everything that can fail on bad input fails before the store is touched: the crew (a bad
  // part or cell) before a store is created
  const core::ChoiceRule rule = core::ParseChoiceRule(o.choose_by);
  PickCrew crew(o.part, o.perception, o.workers, o.arm, o.cell);
  auto store = o.model > 0 ? OpenStore(o.store) : OpenOrCreateStore(o.store);
  std::unique_ptr<core::Discriminator> model;
  if (o.model > 0) model = LoadStoredModel(*store, o.model);
  CheckPartType(*store, o.part);
  crew.Begin(*store, o.seed);
  PickMode mode;
  mode.clear = true;
  mode.outcome_sensor = o.outcome_sensor;
  mode.incremental = o.incremental;
  if (model) {
    mode.training = false;
    mode.discriminator = model.get();
    mode.model_id = o.model;
    mode.rule = rule;
    mode.stop_on_predicted_failure = true;  // with a model, nothing predicted to succeed ends a bin
  }
  const InterruptToken interrupt;
  const Tally t = crew.Run(mode, o.bins, RunCount::kBins, TerminalControl(interrupt, "clear"));
  if (t.interrupted) {
    std::cerr << "\ninterrupted: " << t.trials << " trials of " << t.bins.size()
              << " bins written, the last one marked interrupted; nothing lost\n";
  }
  std::ostringstream what;
  what << "clear " << o.bins << " bins of " << crew.rig().info.part << " (seed " << o.seed << ", "
       << (model ? "model " + std::to_string(o.model) + ", " +
                       std::string(core::ModelKindName(model->kind()))
                 : std::string("training mode"))
       << ") into " << storage::ShownLocation(o.store);
  std::cout << TallyText(t, what.str());
  std::cout << "  " << BinFiguresText(FigureBins(t.bins));
  std::cout << "  failures by first cause: binpick failures " << storage::ShownLocation(o.store)
            << "; each bin: binpick bins " << storage::ShownLocation(o.store) << "\n";
}

}  // namespace

void RegisterClearCommands(CLI::App& app) {
  auto o = std::make_shared<ClearOptions>();
  CLI::App* clear = app.add_subcommand(
      "clear",
      "Pick bins until they are empty or nothing is left to pick (no candidate reachable and "
      "clear of the box; with --model, none predicted to succeed); a grasp that failed on a "
      "pile it left as it was is not tried again there, and a bin whose every candidate is "
      "excluded needs a person. Prints the parts cleared, the success per pick, the bins that "
      "need a person and the picks an hour in cell time (docs/robot-cell.md#emptying-a-bin)");
  clear->add_option("store", o->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  clear->add_option("--bins", o->bins, "Bins to pick, each a new pile of --seed")
      ->capture_default_str();
  clear->add_option("--model", o->model,
                    "Model id in STORE (binpick models STORE); default: training mode (by "
                    "stability index, no discriminator)");
  clear->add_option("--seed", o->seed, "Seed of the bins' piles")->capture_default_str();
  clear->add_option("--part-type", o->part, "Part of the piles (assets/parts)")
      ->capture_default_str();
  clear
      ->add_option("--choose-by", o->choose_by,
                   "With --model, among the candidates predicted to succeed: index (the paper's) "
                   "or score (docs/learning.md)")
      ->check(CLI::IsMember({"index", "score"}))
      ->capture_default_str();
  AddPerceptionOption(clear, o->perception);
  clear->add_flag("--incremental", o->incremental,
                  "After a bin's first pick, a segment that is mostly an earlier one keeps its "
                  "earlier pose, or tracks it where the pick moved it, judged again on the new "
                  "frame by the same gates; the rest is estimated from scratch "
                  "(docs/perception.md#incremental-perception)");
  AddOutcomeSensorOption(clear, o->outcome_sensor);
  AddArmOptions(clear, o->arm);
  AddWorkersOption(clear, o->workers,
                   "Bins picked in parallel, each on its own simulated cell; what is stored "
                   "depends on --seed only, not on this");
  AddCellOption(clear, o->cell);
  clear->callback([o, clear] {
    ResolveCellOptions(clear, o->cell, o->workers, o->part);
    RunClear(*o);
  });

  auto store = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* bins = app.add_subcommand(
      "bins",
      "The bins of STORE picked by binpick clear, each with what was done and left, and "
      "their figures with 95 % intervals");
  bins->add_option("store", *store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  bins->add_flag("--json", *json, "As JSON");
  bins->callback([store, json] {
    auto s = OpenStore(*store);
    const std::vector<storage::BinRecord> all = s->Bins();
    const BinFigures f = FigureBins(all);
    if (*json) {
      std::cout << BinsJson(all, f);
      return;
    }
    if (all.empty()) {
      std::cout << "no bins in " << storage::ShownLocation(*store)
                << " (binpick clear picks them)\n";
      return;
    }
    std::cout << BinTableText(all) << BinFiguresText(f);
  });
}

}  // namespace binpick::app
