// binpick failures / replay / repeatability: why picks failed, each stored simulated pick run
// again, and how repeatable a pick is (docs/failures.md).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/report/replay_frames.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/failure_analysis.h"
#include "app/workflows/replay.h"
#include "app/workflows/stores.h"
#include "app/workflows/trial_runner.h"

namespace binpick::app {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

struct FailuresArgs {
  std::string store;
  int64_t model = 0;
  bool json = false;
  bool bins = false;
};

void RunFailures(const FailuresArgs& a) {
  auto store = OpenStore(a.store);
  std::vector<int64_t> of_bins;
  if (a.bins) {
    for (const storage::BinPick& p : store->BinPicks()) of_bins.push_back(p.trial);
  }
  const FailureBreakdown b = BreakDownPicks(
      *store, a.model > 0 ? std::optional(a.model) : std::nullopt, a.bins ? &of_bins : nullptr);
  if (a.json) {
    std::cout << BreakdownJson(b).dump(2) << "\n";
  } else {
    std::cout << BreakdownText(b);
  }
}

struct ReplayArgs {
  std::string store;
  int64_t trial = 0;
  std::string frames;
  int every = 40;
  std::string size = "800x600";
  bool json = false;
  bool on_current_cell = false;
};

void RunReplay(const ReplayArgs& a) {
  auto store = OpenStore(a.store);
  auto setup = PrepareReplay(*store, a.trial, a.on_current_cell);
  if (!setup) throw std::runtime_error(setup.error());
  ReplaySetup s = std::move(setup).value();
  const bool cell_changed = CellDigest(s.config) != s.trial.pick.cell_digest;
  std::unique_ptr<render::HeadlessUi> ui;
  int width = 0, height = 0;
  if (!a.frames.empty()) {
    std::tie(width, height) = ParseSize(a.size, 64, 48);
    ui = MakeHeadlessUi();  // before the replay: no display, no frames, said at once
  }
  const RecordedReplay recorded = RecordReplay(s, a.every);
  const ReplayComparison& cmp = recorded.comparison;
  const core::PickOutcome& o = cmp.outcome;
  int frames = 0;
  if (ui) frames = WriteReplayFrames(*ui, s, recorded, a.frames, width, height);
  if (a.json) {
    nlohmann::ordered_json j;
    j["trial"] = a.trial;
    j["reproduced"] = cmp.reproduced();
    j["cell_changed"] = cell_changed;
    j["differences"] = cmp.differences;
    std::vector<int64_t> earlier;
    for (const auto& e : s.earlier) earlier.push_back(e.id);
    j["earlier_picks"] = earlier;
    j["result"] = core::PickResultName(o.result);
    j["success"] = o.success;
    j["contacts"] = o.contacts.size();
    j["cause"] = core::PickCauseName(s.trial.pick.cause);
    j["cause_text"] = s.trial.pick.cause_text;
    if (ui) j["frames"] = frames;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "trial " << a.trial << ": replayed on pile " << *s.trial.pile_seed << " after "
              << s.earlier.size() << " earlier pick(s): " << core::PickResultName(o.result) << ", "
              << o.contacts.size() << " contact(s); "
              << (cmp.reproduced() ? "reproduced" : "NOT reproduced")
              << (cell_changed ? " (on the current cell, which differs from the trial's)" : "")
              << "\n";
    for (const std::string& d : cmp.differences) std::cout << "  " << d << "\n";
    std::cout << "  first cause: " << s.trial.pick.cause_text << "\n";
    if (ui) {
      std::cout << "  wrote " << frames << " frame(s) and strip.png (the key moments) to "
                << a.frames << "\n";
    }
  }
  // on a changed cell a different outcome is what the user asked to see, not an error
  if (!cmp.reproduced() && !cell_changed) {
    throw std::runtime_error("trial " + std::to_string(a.trial) + " was not reproduced");
  }
}

struct RepeatArgs {
  std::string store;
  int trials = 100;
  int repeats = 10;
  std::string pose_noise;
  uint64_t seed = 1;
  int workers = DefaultWorkers();
  bool json = false;
};

// the median translation and rotation errors of the executed picks' right target poses
std::optional<std::pair<double, double>> MedianRightPoseError(const FailureBreakdown& b) {
  std::vector<double> m, r;
  for (const PickRow& p : b.picks) {
    if (p.pose != PoseClass::kRight || !p.pose_error) continue;
    m.push_back(p.pose_error->translation);
    r.push_back(p.pose_error->rotation);
  }
  if (m.empty()) return std::nullopt;
  std::nth_element(m.begin(), m.begin() + static_cast<ptrdiff_t>(m.size() / 2), m.end());
  std::nth_element(r.begin(), r.begin() + static_cast<ptrdiff_t>(r.size() / 2), r.end());
  return std::pair{m[m.size() / 2], r[r.size() / 2]};
}

void RunRepeatability(const RepeatArgs& a) {
  auto store = OpenStore(a.store);
  RepeatSettings settings;
  settings.repeats = a.repeats;
  settings.seed = a.seed;
  const FailureBreakdown b = BreakDownPicks(*store, std::nullopt);
  if (!a.pose_noise.empty()) {
    double mm = 0, deg = 0;
    char comma = 0;
    std::istringstream in(a.pose_noise);
    if (!(in >> mm >> comma >> deg) || comma != ',' || !in.eof() || mm < 0 || deg < 0) {
      throw std::invalid_argument("--pose-noise must be MM,DEG (two numbers >= 0), got " +
                                  a.pose_noise);
    }
    settings.pose_noise_m = mm / 1000;
    settings.pose_noise_rad = deg * kDeg;
  } else if (auto median = MedianRightPoseError(b)) {
    std::tie(settings.pose_noise_m, settings.pose_noise_rad) = *median;
  } else {
    throw std::runtime_error(a.store +
                             " has no executed pick with a right pose to take the pose noise "
                             "from: give --pose-noise MM,DEG");
  }
  // the first N replayable picks
  std::vector<ReplaySetup> setups;
  for (const PickRow& p : b.picks) {
    if (static_cast<int>(setups.size()) >= a.trials) break;
    auto s = LoadReplay(*store, p.trial);
    if (s) setups.push_back(std::move(s).value());
  }
  if (setups.empty()) {
    throw std::runtime_error(a.store +
                             " has no simulated pick that can be replayed (executed on "
                             "the simulated cell and recorded with schema 4 or later)");
  }
  std::vector<double> p(setups.size(), 0.0);
  ForEachInParallel(
      setups.size(), a.workers,
      [&](size_t i) {
        if (auto started = StartReplay(setups[i]); !started)
          throw std::runtime_error(started.error());
        p[i] = RepeatPick(setups[i], settings);
        setups[i].cell.reset();
      },
      ProgressBar("repeatability"));
  const Ceiling c = CeilingOf(p);
  int stored_successes = 0;
  for (const ReplaySetup& s : setups)
    stored_successes +=
        s.trial.true_outcome.value_or(s.trial.outcome) == storage::Outcome::kSuccess;
  // precision at rates 10 %, 20 %, … 100 %
  std::vector<std::pair<double, double>> at_rates;
  for (int k = 1; k <= 10; ++k) {
    const size_t idx =
        std::max<size_t>(1, static_cast<size_t>(std::lround(k / 10.0 * p.size()))) - 1;
    at_rates.push_back(c.precision_at_rate[idx]);
  }
  if (a.json) {
    nlohmann::ordered_json j;
    j["trials"] = setups.size();
    j["repeats"] = settings.repeats;
    j["pose_noise"] = {{"mm", settings.pose_noise_m * 1000},
                       {"deg", settings.pose_noise_rad / kDeg}};
    j["pile_noise"] = {{"mm", settings.pile_noise_m * 1000},
                       {"deg", settings.pile_noise_rad / kDeg}};
    j["seed"] = settings.seed;
    j["stored_success_rate"] = static_cast<double>(stored_successes) / setups.size();
    j["mean_p"] = c.base_rate;
    j["ceiling"] = c.accuracy;
    j["precision_at_rate"] = nlohmann::ordered_json::array();
    for (const auto& [rate, precision] : at_rates)
      j["precision_at_rate"].push_back({{"rate", rate}, {"precision", precision}});
    j["picks"] = nlohmann::ordered_json::array();
    for (size_t i = 0; i < setups.size(); ++i) {
      j["picks"].push_back(
          {{"trial", setups[i].trial.id},
           {"p", p[i]},
           {"stored", setups[i].trial.true_outcome.value_or(setups[i].trial.outcome) ==
                          storage::Outcome::kSuccess}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::fixed << std::setprecision(3) << setups.size() << " pick(s) x "
            << settings.repeats << " repeats (grasp noise " << settings.pose_noise_m * 1000
            << " mm, " << settings.pose_noise_rad / kDeg << " deg; pile noise "
            << settings.pile_noise_m * 1000 << " mm, " << settings.pile_noise_rad / kDeg
            << " deg; seed " << settings.seed << ")\n"
            << "  stored success rate " << static_cast<double>(stored_successes) / setups.size()
            << ", mean success fraction p " << c.base_rate << "\n"
            << "  ceiling of any discriminator's accuracy (mean max(p, 1-p)): " << c.accuracy
            << "\n  precision reachable at each rate of predicting success:\n";
  for (const auto& [rate, precision] : at_rates)
    std::cout << "    " << std::setw(5) << rate * 100 << " %  " << precision << "\n";
}

}  // namespace

void RegisterFailureCommands(CLI::App& app) {
  auto fa = std::make_shared<FailuresArgs>();
  CLI::App* failures = app.add_subcommand(
      "failures", "Why picks failed: executed picks by result x first cause x pose x prediction");
  failures->add_option("store", fa->store, "Store: a file (SQLite) or a postgresql:// URL")
      ->required();
  failures->add_option("--model", fa->model,
                       "Model whose predictions to count (default: the newest that predicted)");
  failures->add_flag("--json", fa->json, "Print JSON");
  failures->add_flag("--bins", fa->bins, "Only the picks of bins (binpick clear)");
  failures->callback([fa] { RunFailures(*fa); });

  auto ra = std::make_shared<ReplayArgs>();
  CLI::App* replay = app.add_subcommand(
      "replay", "Execute a stored simulated pick again and compare its outcome and contacts");
  replay->add_option("store", ra->store, "Store: a file (SQLite) or a postgresql:// URL")
      ->required();
  replay->add_option("trial", ra->trial, "Trial id")->required();
  replay->add_option("--frames", ra->frames,
                     "Also draw the pick into DIR (no display needed): frame_NNN.png and "
                     "strip.png, the key moments side by side");
  replay->add_option("--every", ra->every, "Steps between frames (1 ms each)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  replay->add_option("--size", ra->size, "Frame size WxH")->capture_default_str();
  replay->add_flag("--json", ra->json, "Print JSON (\"reproduced\": true|false)");
  replay->add_flag("--on-current-cell", ra->on_current_cell,
                   "Replay a trial recorded on a cell whose settings changed since on the cell as "
                   "it is now, to see what the change does to the pick (exit 0 either way)");
  replay->callback([ra] { RunReplay(*ra); });

  auto pa = std::make_shared<RepeatArgs>();
  CLI::App* rep = app.add_subcommand(
      "repeatability",
      "Execute stored simulated picks again under small perturbations: each pick's success "
      "fraction and the ceiling of any discriminator");
  rep->add_option("store", pa->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  rep->add_option("--trials", pa->trials, "Picks (the first replayable ones)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  rep->add_option("--repeats", pa->repeats, "Executions of each pick")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  rep->add_option("--pose-noise", pa->pose_noise,
                  "MM,DEG: sigma of the grasp's shift and turn about the target (default: the "
                  "median error of the store's right target poses)");
  rep->add_option("--seed", pa->seed, "Seed of the perturbations")->capture_default_str();
  AddWorkersOption(rep, pa->workers, "Repeats run in parallel, each on its own cell");
  rep->add_flag("--json", pa->json, "Print JSON (\"ceiling\")");
  rep->callback([pa] { RunRepeatability(*pa); });
}

}  // namespace binpick::app
