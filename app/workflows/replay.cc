#include "app/workflows/replay.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "app/workflows/assets.h"
#include "app/workflows/trial_runner.h"
#include "core/random.h"
#include "core/sim/cell_settings.h"

namespace binpick::app {
namespace {

using R = core::Result<ReplaySetup>;

std::string Trial(int64_t id) { return "trial " + std::to_string(id); }

// the request a stored executed trial made of the cell
core::PickRequest RequestOf(const storage::TrialRecord& t) {
  return {*t.executed_grasp, t.pick.target_part.value_or(-1)};
}

bool Near(double a, double b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}

// a random rigid turn of σ `rad` about a random axis and a shift of σ `m` per axis
core::Pose Perturbation(core::Rng& rng, double m, double rad, const Eigen::Vector3d& about) {
  Eigen::Vector3d axis(core::StandardNormal(rng), core::StandardNormal(rng),
                       core::StandardNormal(rng));
  if (axis.norm() < 1e-12) axis = Eigen::Vector3d::UnitZ();
  const double angle = rad * core::StandardNormal(rng);
  const Eigen::Vector3d shift(m * core::StandardNormal(rng), m * core::StandardNormal(rng),
                              m * core::StandardNormal(rng));
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  X.translation() = about + shift - X.linear() * about;
  return X;
}

// What LoadReplay (`executed`) and LoadCapture (not, and with the trial's depth frame) share.
// The simulated cell a trial with `digest` was made on: the part's default cell with the
// stored gripper and, where the store kept them, the cell's settings; without them (older
// stores), the cell with the arm's default limits or with the arm unlimited, whichever has the
// digest. When none has it: with `on_current_cell` the cell as it is now (the part's default
// cell, the arm's default limits), else an error value (", ..." to follow the trial's name).
core::Result<sim::CellConfig> CellOf(const core::PartModel& model,
                                     const core::GripperModel& gripper, const std::string& settings,
                                     const std::string& digest, bool on_current_cell) {
  using C = core::Result<sim::CellConfig>;
  const std::string& part = model.name;
  sim::CellConfig config;  // the part and gripper as the store keeps them: no asset read
  config.part = model;
  config.gripper = gripper;
  config.num_parts = kPartsPerPile;
  if (!settings.empty()) {
    sim::CellConfig stored = config;
    try {
      sim::ApplyCellSettingsJson(settings, stored);
    } catch (const std::invalid_argument& e) {
      return C::Error(std::string(": its cell's stored settings are damaged: ") + e.what());
    }
    if (CellDigest(stored) == digest) return C::Ok(std::move(stored));
    if (on_current_cell) return C::Ok(std::move(config));
    return C::Error(" was recorded on another cell: its stored settings rebuild '" + part +
                    "' with digest " + CellDigest(stored).substr(0, 12) + ", the trial's is " +
                    digest.substr(0, 12) + " (the part's assets or the simulator changed since)");
  }
  sim::CellConfig unlimited = config;
  unlimited.physics.arm_force_limit = 0;
  unlimited.physics.stop_force = 0;
  if (CellDigest(config) == digest || on_current_cell) return C::Ok(std::move(config));
  if (CellDigest(unlimited) == digest) return C::Ok(std::move(unlimited));
  return C::Error(" was recorded on another cell: the description of '" + part +
                  "' with its stored gripper has digest " + CellDigest(config).substr(0, 12) +
                  " (" + CellDigest(unlimited).substr(0, 12) +
                  " with the arm unlimited), the trial's is " + digest.substr(0, 12) +
                  " (the part's assets or the cell's settings changed since)");
}

core::Result<ReplaySetup> LoadPile(const storage::Store& store, int64_t trial_id,
                                   bool on_current_cell, bool executed) {
  auto loaded = store.LoadTrial(trial_id, /*sensor_data=*/!executed);
  if (!loaded) return R::Error("no " + Trial(trial_id) + " in " + store.path().string());
  ReplaySetup setup;
  setup.trial = std::move(*loaded);
  const storage::TrialRecord& t = setup.trial;
  if (t.source != storage::TrialSource::kSimulated) {
    return R::Error(Trial(trial_id) + " is " + std::string(storage::SourceName(t.source)) +
                    ", not simulated: only the simulated cell's picks can be replayed");
  }
  if (executed && (t.status != storage::TrialStatus::kExecuted || !t.executed_grasp)) {
    return R::Error(Trial(trial_id) + " was not executed (" +
                    std::string(storage::TrialStatusName(t.status)) + "): nothing to replay");
  }
  // the cell's digest: the pick's, or for a trial that executed nothing its cell row's; and
  // the settings the cell row keeps (stores older than them keep none)
  std::string digest = t.pick.cell_digest;
  std::optional<core::CellInfo> cell_row;
  if (t.cell_id) cell_row = store.LoadCell(*t.cell_id);
  if (digest.empty() && !executed && cell_row) digest = cell_row->digest;
  if (!t.pile_seed || !t.pile_pick || (executed && !t.pick.target_part) || digest.empty() ||
      !t.part_id || !t.gripper_id) {
    return R::Error(Trial(trial_id) +
                    " was recorded without its pile, target or cell digest (a store older "
                    "than schema 4): it cannot be replayed");
  }
  const auto part = store.PartName(*t.part_id);
  const auto gripper = store.LoadGripper(*t.gripper_id);
  if (!part || !gripper)
    return R::Error(Trial(trial_id) + " names a part or gripper the store lacks");
  auto rebuilt = CellOf(StoredPart(store, *t.part_id), *gripper,
                        cell_row ? cell_row->settings_json : "", digest, on_current_cell);
  if (!rebuilt) return R::Error(Trial(trial_id) + rebuilt.error());
  sim::CellConfig config = std::move(rebuilt).value();
  // the pile's earlier picks, from pick 0 up to this one's, each before the next
  std::vector<storage::TrialRecord> earlier;
  const std::vector<int64_t> pile = store.PileTrials(*t.pile_seed);
  int want = *t.pile_pick - 1;
  for (auto it = std::find(pile.rbegin(), pile.rend(), trial_id); want >= 0 && it != pile.rend();
       ++it) {
    if (*it == trial_id) continue;
    auto e = store.LoadTrial(*it, false);
    if (!e || e->pile_pick != want) continue;
    if (e->status != storage::TrialStatus::kExecuted || !e->executed_grasp ||
        !e->pick.target_part) {
      return R::Error(Trial(trial_id) + ": the pile's pick " + std::to_string(want) + " (" +
                      Trial(*it) + ") cannot be executed again");
    }
    earlier.push_back(std::move(*e));
    --want;
  }
  if (want >= 0) {
    return R::Error(Trial(trial_id) + ": pick " + std::to_string(want) + " of its pile " +
                    std::to_string(*t.pile_seed) + " is not in the store");
  }
  std::reverse(earlier.begin(), earlier.end());
  setup.earlier = std::move(earlier);
  setup.config = std::move(config);
  return R::Ok(std::move(setup));
}

}  // namespace

core::Result<ReplaySetup> PrepareReplay(const storage::Store& store, int64_t trial_id,
                                        bool on_current_cell) {
  auto setup = LoadReplay(store, trial_id, on_current_cell);
  if (!setup) return setup;
  ReplaySetup s = std::move(setup).value();
  if (auto started = StartReplay(s); !started) return R::Error(started.error());
  return R::Ok(std::move(s));
}

core::Result<ReplaySetup> LoadReplay(const storage::Store& store, int64_t trial_id,
                                     bool on_current_cell) {
  return LoadPile(store, trial_id, on_current_cell, true);
}

core::Result<ReplaySetup> LoadCapture(const storage::Store& store, int64_t trial_id) {
  return LoadPile(store, trial_id, false, false);
}

core::Result<core::Unit> StartReplay(ReplaySetup& setup) {
  using U = core::Result<core::Unit>;
  const storage::TrialRecord& t = setup.trial;
  auto cell = sim::SimulatedCell::Create(setup.config);
  if (!cell) return U::Error(Trial(t.id) + ": " + cell.error());
  setup.cell = std::move(cell).value();
  if (auto p = setup.cell->NewPile(*t.pile_seed); !p)
    return U::Error(Trial(t.id) + ": " + p.error());
  for (const storage::TrialRecord& e : setup.earlier) {
    auto done = setup.cell->Execute(RequestOf(e));
    if (!done) return U::Error(Trial(t.id) + ": replaying " + Trial(e.id) + ": " + done.error());
  }
  return U::Ok({});
}

ReplayComparison ReplayPick(ReplaySetup& setup,
                            const std::function<void(const sim::PickFrame&)>& observer,
                            int every_steps) {
  const storage::TrialRecord& t = setup.trial;
  setup.cell->SetFrameObserver(observer, every_steps);
  auto done = setup.cell->Execute(RequestOf(t));
  setup.cell->SetFrameObserver({}, 1);
  if (!done) throw std::runtime_error(done.error());
  ReplayComparison cmp;
  cmp.outcome = std::move(done).value();
  const core::PickOutcome& o = cmp.outcome;
  auto differ = [&](const std::string& what, const auto& stored, const auto& replayed) {
    std::ostringstream s;
    s << what << ": stored " << stored << ", replayed " << replayed;
    cmp.differences.push_back(s.str());
  };
  const std::string stored_result =
      t.pick.result ? std::string(core::PickResultName(*t.pick.result)) : "unknown";
  if (stored_result != core::PickResultName(o.result))
    differ("result", stored_result, core::PickResultName(o.result));
  // the replayed cell judges as the simulator did: compare with its judgement, not the sensor's
  const bool stored_success = t.true_outcome.value_or(t.outcome) == storage::Outcome::kSuccess;
  if (stored_success != o.success) differ("success", stored_success, o.success);
  auto compare_opt = [&](const std::string& what, const std::optional<double>& a,
                         const std::optional<double>& b) {
    if (a.has_value() != b.has_value() || (a && !Near(*a, *b, 1e-6))) {
      differ(what, a ? std::to_string(*a) : "none", b ? std::to_string(*b) : "none");
    }
  };
  compare_opt("slip [m]", t.pick.slip, o.slip);
  compare_opt("target push [m]", t.pick.target_push, o.target_push);
  compare_opt("lost slip [m]", t.pick.lost_slip, o.lost_slip);
  compare_opt("hand force [N]", t.pick.hand_force, o.peak_hand_force);
  compare_opt("approach shortfall [m]", t.pick.approach_shortfall, o.approach_shortfall);
  if (t.contacts.size() != o.contacts.size()) {
    differ("contacts", t.contacts.size(), o.contacts.size());
    return cmp;
  }
  for (size_t k = 0; k < o.contacts.size(); ++k) {
    const storage::ContactRecord& a = t.contacts[k];
    const core::FingerContact& b = o.contacts[k];
    const std::string which = "contact " + std::to_string(k);
    if (a.finger != b.finger) differ(which + " finger", a.finger, b.finger);
    if (a.cell_part.value_or(-1) != b.part)
      differ(which + " part", a.cell_part.value_or(-1), b.part);
    if (a.phase != core::PickPhaseName(b.phase))
      differ(which + " phase", a.phase, core::PickPhaseName(b.phase));
    if (!Near(a.time, b.time, 1e-9)) differ(which + " time [s]", a.time, b.time);
    compare_opt(which + " peak force [N]", a.peak_force, b.peak_force);
    compare_opt(which + " part moved [m]", a.part_moved, b.part_moved);
  }
  return cmp;
}

double RepeatPick(ReplaySetup& setup, const RepeatSettings& s) {
  BINPICK_THROW_UNLESS(s.repeats >= 1, "repeats " << s.repeats << " must be >= 1");
  const storage::TrialRecord& t = setup.trial;
  sim::SimulatedCell& cell = *setup.cell;
  const std::vector<core::Pose> start = cell.PartPoses();
  const std::vector<bool> in_bin = cell.PartsInBin();
  const int target = *t.pick.target_part;
  int successes = 0;
  for (int r = 0; r < s.repeats; ++r) {
    core::Rng rng(core::SplitMix64(
        s.seed ^
        core::SplitMix64(static_cast<uint64_t>(t.id) * 1000003u + static_cast<uint64_t>(r))));
    std::vector<core::Pose> poses = start;
    for (size_t i = 0; i < poses.size(); ++i) {
      if (!in_bin[i]) continue;  // set aside: stays where it is
      poses[i] =
          Perturbation(rng, s.pile_noise_m, s.pile_noise_rad, poses[i].translation()) * poses[i];
    }
    if (auto p = cell.SetPile(poses, *t.pile_seed, true); !p) throw std::runtime_error(p.error());
    core::PickRequest request = RequestOf(t);
    // about the target's centre; a pick that meant no known part turns about its grasp
    Eigen::Vector3d centre = request.grasp.X_WG.translation();
    if (target >= 0) {
      if (!cell.PartsInBin()[static_cast<size_t>(target)]) continue;  // settled out: a failure
      centre = cell.PartPoses()[static_cast<size_t>(target)].translation();
    }
    request.grasp.X_WG =
        Perturbation(rng, s.pose_noise_m, s.pose_noise_rad, centre) * request.grasp.X_WG;
    auto done = cell.Execute(request);
    if (!done) throw std::runtime_error(done.error());
    if (done.value().success) ++successes;
  }
  return static_cast<double>(successes) / s.repeats;
}

Ceiling CeilingOf(const std::vector<double>& p) {
  BINPICK_THROW_UNLESS(!p.empty(), "CeilingOf: no picks");
  Ceiling c;
  for (double v : p) {
    c.accuracy += std::max(v, 1 - v);
    c.base_rate += v;
  }
  c.accuracy /= static_cast<double>(p.size());
  c.base_rate /= static_cast<double>(p.size());
  std::vector<double> sorted = p;
  std::sort(sorted.begin(), sorted.end(), std::greater<>());
  double sum = 0;
  for (size_t k = 0; k < sorted.size(); ++k) {
    sum += sorted[k];
    c.precision_at_rate.emplace_back(
        static_cast<double>(k + 1) / static_cast<double>(sorted.size()),
        sum / static_cast<double>(k + 1));
  }
  return c;
}

}  // namespace binpick::app
