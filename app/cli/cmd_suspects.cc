// binpick suspects: the labelled trials of a store in the order their labels are likeliest
// wrong, each with its evidence (docs/learning.md#suspect-scores); --evaluate measures the
// order against the simulator's judgement, --review-top relabels the first trials by replay.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/replay.h"
#include "app/workflows/stores.h"
#include "app/workflows/suspects.h"

namespace binpick::app {
namespace {

struct SuspectsArgs {
  std::string store;
  std::string kind = "rf";
  std::string features = "paper";
  int folds = 5;
  uint64_t seed = 1;
  int top = 20;
  bool json = false;
  bool evaluate = false;
  int review_top = 0;
  std::string by = "replay-review";
};

std::string SensorText(const storage::SensorRecord& s) {
  std::ostringstream out;
  out << std::fixed;
  if (s.sensor) {
    out << core::kOutcomeSensorNames.Name(*s.sensor);
  } else {
    out << (s.readings.opening_after_lift ? "cell" : "-");
  }
  if (s.readings.opening_after_lift)
    out << " " << std::setprecision(1) << *s.readings.opening_after_lift * 1000 << " mm";
  if (s.readings.held_mass)
    out << " " << std::setprecision(0) << *s.readings.held_mass * 1000 << " g";
  if (s.margin)
    out << " (" << std::showpos << std::setprecision(1) << *s.margin << std::noshowpos << " sd)";
  return out.str();
}

nlohmann::ordered_json SuspectJson(const Suspect& s, int rank) {
  auto opt = [](const std::optional<double>& v) {
    return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json();
  };
  return {{"rank", rank},
          {"trial", s.trial_id},
          {"label", storage::LabelName(s.label)},
          {"p_success", s.p_success},
          {"model_doubt", s.model_doubt},
          {"sensor_doubt", s.sensor_doubt},
          {"width_doubt", s.width_doubt},
          {"planned_opening", opt(s.planned_opening)},
          {"score", s.score},
          {"sensor", s.sensed.sensor
                         ? nlohmann::ordered_json(core::kOutcomeSensorNames.Name(*s.sensed.sensor))
                         : nlohmann::ordered_json()},
          {"opening_after_lift", opt(s.sensed.readings.opening_after_lift)},
          {"held_mass", opt(s.sensed.readings.held_mass)},
          {"margin", opt(s.sensed.margin)},
          {"result", s.result ? nlohmann::ordered_json(core::PickResultName(*s.result))
                              : nlohmann::ordered_json()},
          {"cause", core::PickCauseName(s.cause)}};
}

nlohmann::ordered_json FoundJson(const FoundCounts& c) {
  return {{"wrong", c.wrong},
          {"queue", c.queue},
          {"in_top_k", c.in_top_k},
          {"top_10_size", c.top_10_size},
          {"in_top_10", c.in_top_10}};
}

std::string FoundLine(const std::string& name, const FoundCounts& c) {
  std::ostringstream out;
  out << "  " << std::left << std::setw(15) << name << " top k: " << std::setw(28)
      << RateText(c.in_top_k, c.wrong) << " top 10 %: " << RateText(c.in_top_10, c.wrong) << "\n";
  return out.str();
}

// Replays each of the queue's first `n` trials and relabels it by what the replay shows, as a
// reviewer watching it would; returns (reviewed, corrected).
std::pair<int, int> ReviewByReplay(storage::Store& store, const SuspectQueue& q, int n,
                                   const std::string& by) {
  const int count = std::min<int>(n, static_cast<int>(q.suspects.size()));
  const ProgressFn progress = ProgressBar("review by replay");
  int corrected = 0;
  for (int i = 0; i < count; ++i) {
    const Suspect& s = q.suspects[static_cast<size_t>(i)];
    auto setup = PrepareReplay(store, s.trial_id);
    if (!setup) throw std::runtime_error("--review-top: " + setup.error());
    ReplaySetup prepared = std::move(setup).value();
    const ReplayComparison cmp = ReplayPick(prepared);
    const storage::Label seen =
        cmp.outcome.success ? storage::Label::kSuccess : storage::Label::kFailure;
    if (seen != s.label) {
      auto change = store.Relabel(s.trial_id, seen, by,
                                  "suspect review: the replay shows " +
                                      std::string(core::PickResultName(cmp.outcome.result)));
      if (!change) throw std::runtime_error(change.error());
      ++corrected;
    }
    progress({i + 1, count, std::to_string(corrected) + " corrected"});
  }
  return {count, corrected};
}

void RunSuspects(const SuspectsArgs& a) {
  const auto kind = core::ParseModelKind(a.kind);
  if (!kind) {
    throw std::invalid_argument("--kind '" + a.kind + "' is not " +
                                core::kModelKindNames.Alternatives());
  }
  auto store = OpenStore(a.store);
  SuspectOptions o;
  o.kind = *kind;
  o.extra = ParseModelFeatures(a.features);
  o.folds = a.folds;
  o.params.seed = a.seed;
  const SuspectQueue q = RankSuspects(*store, o, ProgressBar("out-of-fold " + a.kind));
  std::optional<OrderComparison> cmp;
  if (a.evaluate) cmp = CompareOrders(q, store->TrueOutcomes(), a.seed);
  const int shown = a.top > 0 ? std::min<int>(a.top, static_cast<int>(q.suspects.size()))
                              : static_cast<int>(q.suspects.size());
  if (a.json) {
    nlohmann::ordered_json j = {{"store", storage::ShownLocation(a.store)},
                                {"kind", a.kind},
                                {"features", a.features},
                                {"folds", a.folds},
                                {"seed", a.seed},
                                {"successes", q.successes},
                                {"failures", q.failures},
                                {"platt", {q.platt_a, q.platt_b}}};
    j["suspects"] = nlohmann::ordered_json::array();
    const std::map<int64_t, storage::Outcome> truth =
        a.evaluate ? store->TrueOutcomes() : std::map<int64_t, storage::Outcome>{};
    for (int i = 0; i < shown; ++i) {
      const Suspect& s = q.suspects[static_cast<size_t>(i)];
      nlohmann::ordered_json row = SuspectJson(s, i + 1);
      if (a.evaluate) {
        const auto it = truth.find(s.trial_id);
        row["true_label"] =
            it == truth.end()
                ? nlohmann::ordered_json()
                : nlohmann::ordered_json(storage::LabelName(storage::LabelOf(it->second)));
      }
      j["suspects"].push_back(row);
    }
    if (cmp) {
      j["evaluation"] = {{"suspect", FoundJson(cmp->suspect)},
                         {"model_alone", FoundJson(cmp->model_alone)},
                         {"uncertainty", FoundJson(cmp->uncertainty)},
                         {"random", FoundJson(cmp->random)}};
    }
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "suspects of " << storage::ShownLocation(a.store) << ": " << q.suspects.size()
              << " labelled trials (" << q.successes << " success, " << q.failures << " failure), "
              << a.kind << " on " << a.features << " features out of fold (" << a.folds
              << " folds, seed " << a.seed << "); the first " << shown << ":\n";
    std::cout << "  rank   trial  label     p(succ)  sensor                  planned  model  "
                 "sensor  width  score  result / first cause\n";
    for (int i = 0; i < shown; ++i) {
      const Suspect& s = q.suspects[static_cast<size_t>(i)];
      std::ostringstream line;
      line << std::fixed << "  " << std::setw(4) << i + 1 << " " << std::setw(7) << s.trial_id
           << "  " << std::left << std::setw(9) << storage::LabelName(s.label) << std::right
           << std::setprecision(3) << std::setw(7) << s.p_success << "  " << std::left
           << std::setw(24) << SensorText(s.sensed) << std::right << std::setprecision(1)
           << std::setw(6) << (s.planned_opening ? *s.planned_opening * 1000 : 0.0) << " mm"
           << std::setprecision(3) << std::setw(6) << s.model_doubt << std::setw(8)
           << s.sensor_doubt << std::setw(7) << s.width_doubt << std::setw(7) << s.score << "  "
           << (s.result ? core::PickResultName(*s.result) : "unknown") << " / "
           << core::PickCauseName(s.cause) << "\n";
      std::cout << line.str();
    }
    if (cmp) {
      std::cout << "against the simulator's judgement: " << cmp->suspect.wrong << " of "
                << cmp->suspect.queue << " labels wrong ("
                << RateText(cmp->suspect.wrong, cmp->suspect.queue)
                << "); found, k = " << cmp->suspect.wrong
                << ", top 10 % = " << cmp->suspect.top_10_size << " trials:\n"
                << FoundLine("suspect score", cmp->suspect)
                << FoundLine("model alone", cmp->model_alone)
                << FoundLine("uncertainty", cmp->uncertainty) << FoundLine("random", cmp->random);
    }
  }
  if (a.review_top > 0) {
    const auto [reviewed, corrected] = ReviewByReplay(*store, q, a.review_top, a.by);
    (a.json ? std::cerr : std::cout)
        << "reviewed the first " << reviewed << " by replay: " << reviewed - corrected
        << " confirmed, " << corrected << " corrected (by " << a.by << ")\n";
  }
}

}  // namespace

void RegisterSuspectsCommand(CLI::App& app) {
  auto a = std::make_shared<SuspectsArgs>();
  CLI::App* c = app.add_subcommand(
      "suspects",
      "The labelled trials of STORE in the order their labels are likeliest wrong: each trial's "
      "out-of-fold probability of its label and its outcome sensor's margin "
      "(docs/learning.md#suspect-scores)");
  c->add_option("store", a->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  c->add_option("--kind", a->kind, "The learner of the out-of-fold probabilities: svm, rf or gbt")
      ->capture_default_str();
  c->add_option("--features", a->features,
                "What the learner reads: paper, along-width, below-tips or palm (as train)")
      ->check(CLI::IsMember({"paper", "along-width", "below-tips", "palm"}))
      ->capture_default_str();
  c->add_option("--folds", a->folds, "Stratified folds (each trial scored by a model without it)")
      ->check(CLI::Range(2, 100))
      ->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the folds and the learner")->capture_default_str();
  c->add_option("--top", a->top, "Trials to list (0: all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_flag("--json", a->json, "JSON instead of the table");
  c->add_flag("--evaluate", a->evaluate,
              "Also count the wrong labels each order finds, against the simulator's judgement "
              "of simulated trials (evaluation only: nothing trains on it)");
  c->add_option("--review-top", a->review_top,
                "Replay the first N trials of the queue and relabel each by what its replay "
                "shows, as a reviewer watching it would (simulated trials)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--by", a->by, "With --review-top: the reviewer named in the label history")
      ->capture_default_str();
  c->callback([a] { RunSuspects(*a); });
}

}  // namespace binpick::app
