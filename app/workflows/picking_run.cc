#include "app/workflows/picking_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <iomanip>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "app/cell_rpc/grpc_cell.h"
#include "app/workflows/text.h"
#include "app/workflows/view_cache.h"
#include "core/file_io.h"

namespace binpick::app {
namespace {

// A rig on the cell at `url`: its part type's model and grasps from assets/parts, checked
// against the mesh the cell says it has.
Rig MakeRemoteRig(const std::string& url, Perception perception, const std::string& wanted_part) {
  auto endpoint = cell_rpc::ParseCellUrl(url);
  if (!endpoint) throw std::invalid_argument(endpoint.error());
  auto cell = cell_rpc::GrpcCell::Connect(endpoint.value());
  if (!cell) throw std::runtime_error(cell.error());
  Rig rig;
  rig.cell = std::move(cell).value();
  rig.info = DescribeWithDigest(*rig.cell);
  const std::string& part = rig.info.part;
  if (!wanted_part.empty() && wanted_part != part) {
    throw std::invalid_argument("--part-type " + wanted_part + ": the cell at " + url +
                                " has piles of " + part);
  }
  const core::PartModel model = LoadPart(part);
  rig.sensor_model = core::OutcomeSensorModel::For(rig.info.gripper, model);
  rig.db = LoadGraspDatabase(part);
  const std::filesystem::path mesh_file = PartMeshFile(part);
  rig.mesh_format = MeshFormatOf(mesh_file);
  rig.part_json = core::PartModelToJson(model, mesh_file.filename().string());
  auto mesh = core::ReadBinaryFile(mesh_file);
  if (!mesh) throw std::runtime_error(mesh.error());
  rig.mesh = std::move(mesh).value();
  const std::string local = storage::Sha256Hex(
      std::string_view(reinterpret_cast<const char*>(rig.mesh.data()), rig.mesh.size()));
  if (!rig.info.part_mesh_sha256.empty() && rig.info.part_mesh_sha256 != local) {
    throw std::runtime_error("cell " + url + ": its " + part + " mesh (SHA-256 " +
                             rig.info.part_mesh_sha256.substr(0, 12) + "…) is not " +
                             mesh_file.string() + " (" + local.substr(0, 12) +
                             "…): the pipeline would plan for another part");
  }
  core::PipelineConfig config =
      PipelineConfigFor(rig.info, model, rig.db.grasps, perception == Perception::kFrame);
  auto estimator = CachedPoseEstimator(config.part_mesh, config.pose);
  rig.pipeline = std::make_unique<core::PickingPipeline>(std::move(config), std::move(estimator));
  return rig;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Tells the workers to stop and joins them when the writer's scope ends, however it ends: a
// write that throws (a full disk, a lost server) reaches the caller as its error, with no
// worker left running.
class JoinWorkers {
 public:
  JoinWorkers(std::vector<std::thread>& pool, std::function<void()> stop)
      : pool_(pool), stop_(std::move(stop)) {}
  ~JoinWorkers() {
    stop_();
    for (std::thread& w : pool_) {
      if (w.joinable()) w.join();
    }
  }
  JoinWorkers(const JoinWorkers&) = delete;
  JoinWorkers& operator=(const JoinWorkers&) = delete;

 private:
  std::vector<std::thread>& pool_;
  std::function<void()> stop_;
};

}  // namespace

// Reads the part and its grasp database and builds the simulated cell: everything that can
// fail on bad input, before any store is touched.
Rig MakeCellRig(const std::string& part, const ArmLimits& arm) {
  for (auto [v, name] : {std::pair{arm.force_limit, "--arm-force-limit"},
                         {arm.collision_stop, "--collision-stop"}}) {
    if (!(v >= 0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string(name) + " " + std::to_string(v) +
                                  ": must be a force >= 0 N (0: none)");
    }
  }
  Rig rig;
  rig.config = DefaultCellConfig(part, kPartsPerPile);
  rig.config.physics.arm_force_limit = arm.force_limit;
  rig.config.physics.stop_force = arm.collision_stop;
  rig.db = LoadGraspDatabase(part);
  const std::filesystem::path mesh_file = PartMeshFile(part);
  rig.mesh_format = MeshFormatOf(mesh_file);
  rig.part_json = core::PartModelToJson(rig.config.part, mesh_file.filename().string());
  auto mesh = core::ReadBinaryFile(mesh_file);
  if (!mesh) throw std::runtime_error(mesh.error());
  rig.mesh = std::move(mesh).value();
  rig.cell = MakeCell(rig.config);
  rig.info = DescribeWithDigest(*rig.cell);
  rig.sensor_model = core::OutcomeSensorModel::For(rig.config.gripper, rig.config.part);
  return rig;
}

std::string_view PerceptionName(Perception perception) { return kPerceptionNames.Name(perception); }

std::optional<Perception> ParsePerception(std::string_view name) {
  return kPerceptionNames.Parse(name);
}

Rig MakeRig(const std::string& part, Perception perception, const ArmLimits& arm,
            const std::string& cell, std::shared_ptr<const core::PoseEstimator> estimator) {
  if (!cell.empty()) return MakeRemoteRig(cell, perception, part);
  Rig rig = MakeCellRig(part, arm);  // its cell is the simulated one
  core::PipelineConfig config = SimPipelineConfig(static_cast<const sim::SimulatedCell&>(*rig.cell),
                                                  rig.db.grasps, perception == Perception::kFrame);
  if (!estimator) estimator = CachedPoseEstimator(config.part_mesh, config.pose);
  rig.pipeline = std::make_unique<core::PickingPipeline>(std::move(config), std::move(estimator));
  return rig;
}

// The part (once per store) and the gripper rows of the run.
void AddToStore(Rig& rig, storage::Store& store) {
  rig.part_id =
      store.EnsurePart(rig.info.part, rig.mesh_format, rig.mesh, rig.db.grasps, "m", rig.part_json);
  rig.gripper_id = store.AddGripper(rig.info.gripper);
  rig.cell_id = store.AddCell(rig.info);
}

// Writes the trial with its chooser's verdict (the model's prediction of the executed grasp);
// returns its id. The one write of collect, pick, experiment and the GUI's Run panel.
int64_t StoreTrial(storage::Store& store, const PickTrial& trial) {
  const int64_t id = store.AddTrial(trial.record);
  for (const storage::PredictionRecord& p : trial.record.predictions)
    store.AddPredictions(p.model_id, {{id, p.prediction}});
  return id;
}

void CountTrial(Tally& t, const PickTrial& trial, int64_t id) {
  ++t.trials;
  for (const auto& [stage, s] : trial.record.timings) t.timings[stage].push_back(s);
  t.candidates.push_back(static_cast<double>(trial.record.candidates.size()));
  t.accepted_poses.push_back(static_cast<double>(
      std::count_if(trial.record.poses.begin(), trial.record.poses.end(),
                    [](const storage::PartPoseRecord& p) { return p.accepted; })));
  if (trial.record.status == storage::TrialStatus::kNothingToPick) ++t.nothing;
  if (trial.record.status == storage::TrialStatus::kSkipped) ++t.skipped;
  if (!trial.executed) return;
  ++t.executed;
  t.successes += trial.success;
  t.sensed_successes += trial.sensed_success;
  t.labels_wrong += trial.sensed_success != trial.success;
  if (const auto& s = trial.record.sensed.sensor) t.sensor = *s;
  t.executed_ids.push_back(id);
  if (!trial.record.predictions.empty()) {
    t.confusion.Add(trial.success ? 1 : -1,
                    trial.record.predictions.front().prediction.success ? 1 : -1);
  }
}

namespace {

// The piles in flight between the workers and the writer, by pile index.
struct PileQueue {
  struct Pile {
    std::vector<PickTrial> trials;
    bool done = false;
    BinSummary bin;  // how the pile ended, once done
  };
  std::mutex mutex;
  std::condition_variable changed;
  std::map<int, Pile> piles;
  int next_to_start = 0;  // the next pile a worker takes
  int writing = 0;        // the pile the writer stores from
  int lookahead = 1;      // piles a worker may start beyond the one being written
  bool stop = false;
  std::exception_ptr error;
  // lockstep: a worker hands a trial over and waits until it is written and the writer wants
  // another; `picking` says a trial is being made, `handed` and `written` count them
  bool lockstep = false;
  bool picking = false;
  int64_t handed = 0, written = 0;
};

// A worker: takes the next pile, hands its trials over one by one, until told to stop.
void PickPiles(PileQueue& q, PickTrialRunner& runner, const PickMode& mode) {
  for (;;) {
    int k = 0;
    {
      std::unique_lock lock(q.mutex);
      q.changed.wait(lock, [&] { return q.stop || q.next_to_start < q.writing + q.lookahead; });
      if (q.stop) return;
      k = q.next_to_start++;
      q.piles[k];
      q.picking = true;
    }
    BinSummary bin;
    try {
      bin = runner.PickPile(k, mode, [&](PickTrial trial) {
        std::unique_lock lock(q.mutex);
        if (!q.stop) {
          q.piles[k].trials.push_back(std::move(trial));
          ++q.handed;
          q.changed.notify_all();
          if (q.lockstep) q.changed.wait(lock, [&] { return q.stop || q.written == q.handed; });
        }
        q.picking = !q.stop;
        return !q.stop;
      });
    } catch (...) {
      std::lock_guard lock(q.mutex);
      if (!q.error) q.error = std::current_exception();
      q.stop = true;
      q.picking = false;
      q.changed.notify_all();
      return;
    }
    std::lock_guard lock(q.mutex);
    q.piles[k].done = true;
    q.piles[k].bin = bin;
    q.picking = false;
    q.changed.notify_all();
  }
}

}  // namespace

PickCrew::PickCrew(const std::string& part, Perception perception, int workers,
                   const ArmLimits& arm, const std::string& cell) {
  if (workers < 1) {
    throw std::invalid_argument("--workers " + std::to_string(workers) + ": must be at least 1");
  }
  if (!cell.empty() && workers > 1) {
    throw std::invalid_argument("--workers " + std::to_string(workers) + " with --cell " + cell +
                                ": a remote cell is one cell, picked by one worker");
  }
  lockstep_ = !cell.empty();
  rigs_.resize(static_cast<size_t>(workers));
  // bad input fails here, once; the other workers' pipelines share its pose estimator (1.5 s of
  // CPU to build, const once built)
  rigs_[0] = std::make_unique<Rig>(MakeRig(part, perception, arm, cell));
  const std::shared_ptr<const core::PoseEstimator> estimator =
      rigs_[0]->pipeline->shared_estimator();
  std::vector<std::thread> builders;
  std::vector<std::exception_ptr> errors(rigs_.size());
  for (size_t w = 1; w < rigs_.size(); ++w) {
    builders.emplace_back([&, w] {
      try {
        rigs_[w] = std::make_unique<Rig>(MakeRig(part, perception, arm, "", estimator));
      } catch (...) {
        errors[w] = std::current_exception();
      }
    });
  }
  for (std::thread& b : builders) b.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

PickCrew::~PickCrew() = default;

void PickCrew::Begin(storage::Store& store, uint64_t seed) {
  AddToStore(rig(), store);
  runners_.clear();
  for (const std::unique_ptr<Rig>& r : rigs_) {
    r->part_id = rig().part_id;
    r->gripper_id = rig().gripper_id;
    r->cell_id = rig().cell_id;
    runners_.push_back(std::make_unique<PickTrialRunner>(r->cell.get(), r->pipeline.get(),
                                                         r->part_id, r->gripper_id, seed,
                                                         r->cell_id, r->sensor_model));
  }
  store_ = &store;
  next_pile_ = 0;
}

namespace {

double TrialCycleSeconds(const PickTrial& trial) {
  for (const auto& [stage, s] : trial.record.timings) {
    if (stage == "cycle") return s;
  }
  return 0;
}

}  // namespace

Tally PickCrew::Run(const PickMode& mode, int n, RunCount count, const RunControl& control,
                    const std::function<void(const PickTrial&, int64_t)>& on_trial) {
  if (store_ == nullptr) throw std::logic_error("PickCrew::Run before Begin");
  if (count == RunCount::kBins && !mode.clear) {
    throw std::invalid_argument("a run of bins picks each pile as a bin (PickMode::clear)");
  }
  Tally t;
  std::optional<storage::BinRecord> bin;  // the bin being written (mode.clear)
  const auto counted = [&] {
    switch (count) {
      case RunCount::kTrials:
        return t.trials;
      case RunCount::kPicks:
        return t.executed;
      case RunCount::kBins:
        break;
    }
    return static_cast<int>(t.bins.size());
  };
  const auto end_bin = [&](const BinSummary& summary) {
    bin->end = summary.end;
    if (summary.parts) bin->parts = summary.parts;
    bin->parts_left = summary.parts_left;
    bin->parts_visible = summary.parts_visible;
    bin->exclusions = summary.exclusions;
    store_->UpdateBin(*bin);
    t.bins.push_back(*bin);
    bin.reset();
  };
  const auto start = std::chrono::steady_clock::now();
  PileQueue q;
  q.next_to_start = q.writing = next_pile_;
  q.lockstep = lockstep_;
  // a worker rarely waits for a long pile to be written; in lockstep the next pile begins only
  // once the run wants it
  q.lookahead = lockstep_ ? 1 : 4 * workers();
  std::vector<std::thread> pool;
  JoinWorkers join(pool, [&q] {
    std::lock_guard lock(q.mutex);
    q.stop = true;
    q.changed.notify_all();
  });
  for (const std::unique_ptr<PickTrialRunner>& r : runners_) {
    pool.emplace_back(PickPiles, std::ref(q), std::ref(*r), std::cref(mode));
  }
  size_t taken = 0;  // trials of pile q.writing already written
  std::optional<int> last_pile;
  // a bound on trials that execute nothing, so a pile the pipeline cannot read ends the run
  auto wanted = [&] {
    return counted() < n && (count == RunCount::kBins || t.trials < 20 * n + 20) &&
           !control.cancelled();
  };
  while (wanted() || control.cancelled()) {
    PickTrial trial;
    {
      std::unique_lock lock(q.mutex);
      // once cancelled, a lockstep run still writes the trial being made: the cell did it
      if (control.cancelled() && !(q.lockstep && (q.picking || q.handed > q.written))) break;
      auto ready = [&] {
        const auto it = q.piles.find(q.writing);
        return q.error ||
               (it != q.piles.end() && (it->second.trials.size() > taken || it->second.done));
      };
      // wake now and then to see the cancel token
      if (!q.changed.wait_for(lock, std::chrono::milliseconds(100), ready)) continue;
      if (q.error) break;
      PileQueue::Pile& pile = q.piles[q.writing];
      if (pile.trials.size() == taken) {  // done: on to the next pile
        if (bin) {
          end_bin(pile.bin);
          // the run's last bin: no worker starts another (in lockstep, no pick is made)
          if (!wanted()) q.stop = true;
        }
        q.piles.erase(q.writing++);
        taken = 0;
        q.changed.notify_all();
        continue;
      }
      trial = std::move(pile.trials[taken++]);
    }
    if (mode.clear) {
      if (!bin) {
        bin.emplace();
        bin->pile_seed = trial.record.pile_seed;
        bin->part_id = trial.record.part_id;
        bin->cell_id = trial.record.cell_id;
        bin->mode =
            mode.training ? storage::TrialMode::kTraining : storage::TrialMode::kDiscriminator;
        if (!mode.training) bin->model_id = mode.model_id;
        bin->id = store_->AddBin(*bin);
      }
      trial.record.bin_id = bin->id;
      ++bin->trials;
      bin->picks += trial.executed;
      bin->successes += trial.success;
      bin->cell_seconds += TrialCycleSeconds(trial);
      store_->UpdateBin(*bin);
    }
    const int64_t id = StoreTrial(*store_, trial);
    last_pile = q.writing;
    if (on_trial) on_trial(trial, id);
    CountTrial(t, trial, id);
    control.Report(
        counted(), n,
        std::to_string(t.successes) + " of " + std::to_string(t.executed) + " picks succeeded");
    if (q.lockstep) {
      const bool more = wanted();
      std::lock_guard lock(q.mutex);
      if (!more) q.stop = true;
      ++q.written;
      q.changed.notify_all();
      if (!more) break;
    }
  }
  {
    std::lock_guard lock(q.mutex);
    q.stop = true;
    q.changed.notify_all();
  }
  for (std::thread& w : pool) w.join();
  if (bin) end_bin(BinSummary{});  // the run ended within the bin: interrupted
  if (q.error) std::rethrow_exception(q.error);
  if (last_pile) next_pile_ = *last_pile + 1;
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  t.interrupted = control.cancelled();
  return t;
}

JobTally PickCrew::RunJob(const PickMode& mode, const JobSpec& job, const RunControl& control) {
  if (store_ == nullptr) throw std::logic_error("PickCrew::RunJob before Begin");
  const auto started = store_->StartJob(job.name, job.settings, job.piles);
  if (!started) throw std::invalid_argument(started.error());
  // the workers claim through a connection of their own while the writer writes through store_
  auto opened = storage::Store::Open(store_->location(), storage::Store::Mode::kOpenExisting);
  if (!opened) throw std::runtime_error(opened.error());
  const std::unique_ptr<storage::Store> claims = std::move(opened).value();
  std::mutex claims_mutex;
  struct Finished {
    int pile = 0;
    std::vector<PickTrial> trials;
  };
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<Finished> finished;
  int active = workers();
  bool stop = false;
  std::exception_ptr error;
  auto pick_claimed_piles = [&](PickTrialRunner& runner) {
    try {
      for (;;) {
        {
          std::lock_guard lock(mutex);
          if (stop) break;
        }
        storage::PileClaim c;
        {
          std::lock_guard lock(claims_mutex);
          c = claims->ClaimPile(job.name, job.worker, job.lease_seconds);
        }
        if (c.kind == storage::PileClaim::Kind::kDone) break;
        if (c.kind == storage::PileClaim::Kind::kWait) {  // others' claims may yet lapse
          std::unique_lock lock(mutex);
          changed.wait_for(lock, std::chrono::milliseconds(500), [&] { return stop; });
          continue;
        }
        Finished f{c.pile, {}};
        bool whole = true;
        runner.PickPile(c.pile, mode, [&](PickTrial trial) {
          std::lock_guard lock(mutex);
          if (stop) return whole = false;
          f.trials.push_back(std::move(trial));
          return true;
        });
        if (!whole) break;
        std::lock_guard lock(mutex);
        finished.push_back(std::move(f));
        changed.notify_all();
      }
    } catch (...) {
      std::lock_guard lock(mutex);
      if (!error) error = std::current_exception();
      stop = true;
    }
    std::lock_guard lock(mutex);
    --active;
    changed.notify_all();
  };

  JobTally out;
  const auto start = std::chrono::steady_clock::now();
  auto renewed = start;
  std::vector<std::thread> pool;
  JoinWorkers join(pool, [&] {
    std::lock_guard lock(mutex);
    stop = true;
    changed.notify_all();
  });
  for (const std::unique_ptr<PickTrialRunner>& r : runners_) {
    pool.emplace_back(pick_claimed_piles, std::ref(*r));
  }
  for (;;) {
    std::optional<Finished> f;
    {
      std::unique_lock lock(mutex);
      changed.wait_for(lock, std::chrono::milliseconds(100),
                       [&] { return !finished.empty() || active == 0 || error; });
      if (control.cancelled()) stop = true;
      if (error || (finished.empty() && active == 0)) break;
      if (!finished.empty()) {
        f = std::move(finished.front());
        finished.pop_front();
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - renewed).count() > job.lease_seconds / 3) {
      std::lock_guard lock(claims_mutex);
      claims->RenewClaims(job.name, job.worker, job.lease_seconds);
      renewed = now;
    }
    if (!f) continue;  // woken to renew or to see the cancel token
    std::vector<storage::TrialRecord> records;
    records.reserve(f->trials.size());
    for (const PickTrial& t : f->trials) records.push_back(t.record);
    const auto ids = store_->CompletePile(job.name, f->pile, job.worker, records);
    if (!ids) {
      ++out.lost_claims;
      continue;
    }
    ++out.piles_written;
    for (std::size_t i = 0; i < f->trials.size(); ++i)
      CountTrial(out.tally, f->trials[i], (*ids)[i]);
    control.Report(out.piles_written, job.piles,
                   std::to_string(out.tally.successes) + " of " +
                       std::to_string(out.tally.executed) + " picks succeeded");
  }
  {
    std::lock_guard lock(mutex);
    stop = true;
    changed.notify_all();
  }
  for (std::thread& w : pool) w.join();
  // piles in progress go back at once rather than when their claims lapse
  claims->ReleaseClaims(job.name, job.worker);
  if (error) std::rethrow_exception(error);
  out.tally.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.tally.interrupted = control.cancelled();
  out.status = store_->Job(job.name).value_or(storage::JobStatus{});
  return out;
}

std::string TallyText(const Tally& t, const std::string& what) {
  std::ostringstream out;
  out << what << ": " << t.trials << " trials, " << t.executed << " picks executed, " << t.successes
      << " succeeded (" << RateText(t.successes, t.executed) << "), " << t.nothing
      << " found nothing to pick, " << t.skipped << " skipped; " << std::fixed
      << std::setprecision(1) << t.seconds << " s (" << std::setprecision(0)
      << (t.seconds > 0 ? 3600 * t.trials / t.seconds : 0) << " trials/hour)\n";
  if (t.sensor && *t.sensor != core::OutcomeSensor::kTruth) {
    out << "  labelled by the " << core::kOutcomeSensorNames.Name(*t.sensor)
        << " sensor: " << t.sensed_successes << " success, " << t.executed - t.sensed_successes
        << " failure; " << t.labels_wrong << " of " << t.executed
        << " labels differ from the simulator's (" << RateText(t.labels_wrong, t.executed) << ")\n";
  }
  out << "  median per trial: " << Median(t.accepted_poses) << " accepted poses, "
      << Median(t.candidates) << " candidates; stage times:";
  for (const char* stage : {"new pile", "capture", "segment", "pose", "candidates", "select",
                            "decide", "execute", "cycle"}) {
    const auto it = t.timings.find(stage);
    if (it == t.timings.end()) continue;
    out << " " << stage << " " << std::setprecision(3) << Median(it->second) << " s";
  }
  out << "\n";
  return out.str();
}

}  // namespace binpick::app
