// binpick nothing-to-pick: the trials that found nothing to pick, each pile rebuilt in the
// simulator to the moment of its capture: how many parts the camera saw at least half, and
// where the pipeline lost them (no part-sized segment, no pose accepted, no grasp qualified).
#include <algorithm>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/workflows/replay.h"
#include "app/workflows/stores.h"

namespace binpick::app {
namespace {

struct UnpickedArgs {
  std::string store;
  int min_parts = 3;
  double min_visible = 0.5;
  int workers = DefaultWorkers();
  bool list = false;
  bool json = false;
};

// One trial that found nothing to pick.
struct Unpicked {
  int64_t trial = 0;
  int visible_parts = 0;             // parts at least min_visible visible in its capture
  bool same_capture = false;         // the rebuilt capture equals the stored one, pixel for pixel
  int part_sized = 0;                // part-sized segments
  int poses = 0, accepted = 0;       // estimates, and those accepted
  std::map<std::string, int> gates;  // gate → estimates it rejected
  std::map<std::string, int> fates;  // candidate fate → candidates
  std::string stage;                 // where the parts were lost
};

std::string StageOf(const Unpicked& u) {
  if (u.part_sized == 0) return "no part-sized segment";
  if (u.accepted == 0) return "no pose accepted";
  return "no grasp reachable and clear of the box";
}

// The stored trial's segments, poses and candidates: where it lost its parts.
Unpicked Describe(const storage::TrialRecord& t) {
  Unpicked u;
  u.trial = t.id;
  for (const core::Segment& s : t.segments) u.part_sized += s.part_sized;
  for (const storage::PartPoseRecord& p : t.poses) {
    ++u.poses;
    u.accepted += p.accepted;
    if (p.rejected_by)
      for (const std::string& g : *p.rejected_by) ++u.gates[g];
  }
  for (const storage::CandidateRecord& c : t.candidates)
    ++u.fates[std::string(core::CandidateFateName(c.fate))];
  u.stage = StageOf(u);
  return u;
}

std::vector<Unpicked> Measure(const storage::Store& store, const std::vector<int64_t>& ids,
                              const UnpickedArgs& a) {
  std::vector<ReplaySetup> setups;
  std::vector<Unpicked> out;
  for (const int64_t id : ids) {
    auto s = LoadCapture(store, id);
    if (!s) throw std::runtime_error(s.error());
    out.push_back(Describe(s.value().trial));
    setups.push_back(std::move(s).value());
  }
  ForEachInParallel(
      setups.size(), a.workers,
      [&](size_t i) {
        if (auto started = StartReplay(setups[i]); !started)
          throw std::runtime_error(started.error());
        // the cell's sensor noise follows the pile's captures: one before each earlier pick
        for (size_t k = 0; k < setups[i].earlier.size(); ++k) (void)setups[i].cell->Capture();
        auto frame = setups[i].cell->Capture();
        if (!frame)
          throw std::runtime_error("trial " + std::to_string(ids[i]) + ": " + frame.error());
        const std::optional<core::DepthImage>& stored = setups[i].trial.depth;
        out[i].same_capture = stored && frame.value().depth == stored->depth;
        const std::vector<double> visible = setups[i].cell->VisibleFractions();
        out[i].visible_parts = static_cast<int>(std::count_if(
            visible.begin(), visible.end(), [&](double v) { return v >= a.min_visible; }));
        setups[i].cell.reset();
      },
      ProgressBar("nothing-to-pick"));
  return out;
}

void Print(const UnpickedArgs& a, int trials, const std::vector<Unpicked>& u) {
  const int seen = static_cast<int>(std::count_if(
      u.begin(), u.end(), [&](const Unpicked& x) { return x.visible_parts >= a.min_parts; }));
  std::map<std::string, int> stages, gates, fates;
  for (const Unpicked& x : u) {
    if (x.visible_parts < a.min_parts) continue;
    ++stages[x.stage];
    for (const auto& [g, n] : x.gates) gates[g] += n;
    for (const auto& [f, n] : x.fates) fates[f] += n;
  }
  const int same = static_cast<int>(
      std::count_if(u.begin(), u.end(), [](const Unpicked& x) { return x.same_capture; }));
  const std::string parts = "at least " + std::to_string(a.min_parts) + " parts at least " +
                            Percent(a.min_visible) + " visible";
  if (a.json) {
    nlohmann::ordered_json j;
    j["trials"] = trials;
    j["nothing_to_pick"] = u.size();
    j["min_parts"] = a.min_parts;
    j["min_visible"] = a.min_visible;
    j["nothing_to_pick_while_visible"] = seen;
    j["rebuilt_equal_to_stored"] = same;
    j["stages"] = stages;
    j["rejecting_gates"] = gates;
    j["candidate_fates"] = fates;
    j["list"] = nlohmann::ordered_json::array();
    for (const Unpicked& x : u) {
      j["list"].push_back({{"trial", x.trial},
                           {"visible_parts", x.visible_parts},
                           {"part_sized_segments", x.part_sized},
                           {"poses", x.poses},
                           {"accepted", x.accepted},
                           {"same_capture", x.same_capture},
                           {"stage", x.stage}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << a.store << ": " << trials << " trials, " << static_cast<int>(u.size())
            << " found nothing to pick (" << RateText(static_cast<int>(u.size()), trials) << ")\n"
            << "  with " << parts << " in the capture: " << seen << " (" << RateText(seen, trials)
            << ")\n"
            << "  rebuilt captures equal to the stored ones, pixel for pixel: " << same << " of "
            << u.size() << "\n";
  if (seen == 0) return;
  std::cout << "  where the pipeline lost them, in those " << seen << " trials:\n";
  for (const auto& [stage, n] : stages)
    std::cout << "    " << std::setw(4) << n << "  " << stage << "\n";
  if (!gates.empty()) {
    std::cout << "  estimates rejected by each gate (an estimate can fail several):";
    for (const auto& [g, n] : gates) std::cout << " " << g << " " << n << ";";
    std::cout << "\n";
  }
  if (!fates.empty()) {
    std::cout << "  candidates by fate:";
    for (const auto& [f, n] : fates) std::cout << " " << f << " " << n << ";";
    std::cout << "\n";
  }
  if (!a.list) return;
  std::cout << "trial  visible parts  part-sized segments  poses  accepted  stage\n";
  for (const Unpicked& x : u) {
    std::cout << std::setw(5) << x.trial << "  " << std::setw(13) << x.visible_parts << "  "
              << std::setw(19) << x.part_sized << "  " << std::setw(5) << x.poses << "  "
              << std::setw(8) << x.accepted << "  " << x.stage << "\n";
  }
}

void RunUnpicked(const UnpickedArgs& a) {
  auto store = OpenStore(a.store);
  const int64_t trials = store->TrialCount();
  const std::vector<int64_t> ids = store->TrialsWithStatus(storage::TrialStatus::kNothingToPick);
  Print(a, static_cast<int>(trials), Measure(*store, ids, a));
}

}  // namespace

void RegisterUnpickedCommand(CLI::App& app) {
  auto a = std::make_shared<UnpickedArgs>();
  CLI::App* c = app.add_subcommand(
      "nothing-to-pick",
      "Trials that found nothing to pick: each pile rebuilt in the simulator to its capture, "
      "the parts the camera saw, and where the pipeline lost them");
  c->add_option("store", a->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  c->add_option("--min-parts", a->min_parts, "Parts that must be visible to count a trial")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--min-visible", a->min_visible,
                "Fraction of a part's pixels (as if alone) the capture must show")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  AddWorkersOption(c, a->workers, "Piles rebuilt in parallel, each on its own cell");
  c->add_flag("--list", a->list, "Also list every such trial");
  c->add_flag("--json", a->json, "Print JSON (\"nothing_to_pick_while_visible\")");
  c->callback([a] { RunUnpicked(*a); });
}

}  // namespace binpick::app
