// The store's benchmarks (figures in docs/performance.md). A plain program: some runs take
// seconds and are run once, which Google Benchmark's repetition model does not suit.
//   build/bench/binpick_store_bench [DIR [TRIALS [POSTGRES_URL]]]
// With POSTGRES_URL (a cluster's admin database, e.g. postgresql:///postgres?host=/tmp/pg), every
// stage runs on a SQLite file in DIR and on a fresh PostgreSQL database of that cluster.
#include <libpq-fe.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/random.h"
#include "core/synthetic_scenes.h"
#include "storage/codecs.h"
#include "storage/store.h"

namespace {

using binpick::core::Rng;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A 640x480 Xtion-like view of a bin of nine box parts from 0.8 m above, straight down:
// depth noise 1.425e-3 z^2 m (Khoshelham's Kinect model), 1 mm quantisation, 1 % missing.
binpick::core::DepthImage BinDepth(Rng& rng) {
  using namespace binpick::core;
  std::vector<SceneBox> parts;
  for (int i = 0; i < 9; ++i) {
    SceneBox b;
    b.size = {UniformReal(rng, 0.05, 0.09), UniformReal(rng, 0.025, 0.045),
              UniformReal(rng, 0.02, 0.04)};
    b.X_WB.linear() =
        Eigen::AngleAxisd(UniformReal(rng, 0, M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    b.X_WB.translation() = Eigen::Vector3d(UniformReal(rng, -0.15, 0.15),
                                           UniformReal(rng, -0.1, 0.1), 0.5 * b.size.z());
    parts.push_back(b);
  }
  DepthImage d;
  d.X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  d.X_WC.translation() = Eigen::Vector3d(0, 0, 0.8);
  d.depth.resize(640 * 480);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      // the pixel's ray meets the floor at (x, y); the top surface there stands in for the hit
      const double x = (u - d.camera.cx) / d.camera.fx * 0.8;
      const double y = -(v - d.camera.cy) / d.camera.fy * 0.8;
      const double top = TopSurfaceHeight(parts, x, y).value_or(0.0);
      const double z = 0.8 - top;
      const double noisy = z + 1.425e-3 * z * z * StandardNormal(rng);
      d.depth[v * 640 + u] =
          UniformUnit(rng) < 0.01 ? 0 : static_cast<uint16_t>(std::lround(noisy * 1000));
    }
  }
  return d;
}

// The bench part's grasp database: 1,000 grasps (the bracket's size) at analytic poses.
std::vector<binpick::core::GraspRecord> BenchGrasps() {
  std::vector<binpick::core::GraspRecord> db;
  for (int i = 0; i < 1000; ++i) {
    binpick::core::GraspRecord g;
    g.X_OG.linear() =
        Eigen::AngleAxisd(0.0061 * i, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    g.X_OG.translation() = Eigen::Vector3d(0.01 * std::sin(i), 0.01 * std::cos(i), 0.02);
    g.finger_joint_angles = {0.2 + 0.0002 * i, 0.2 + 0.0002 * i};
    g.stability = 1.0 / (1 + i % 97);
    db.push_back(g);
  }
  return db;
}

// the bench part in `store`, with its grasps; its id
int64_t AddBenchPart(binpick::storage::Store& store) {
  const int64_t part = store.AddPart("bench_part", "stl", std::vector<uint8_t>{1, 2, 3});
  store.SetGraspDatabase(part, BenchGrasps());
  return part;
}

// A trial as the cell writes it for a bracket pile: 9 poses, 7 of them accepted, and the
// 7,000 candidates of the 1,000-grasp database at them (core::MakeCandidates) with the fates
// of the bin-clearing study's training-mode trials: one chosen, 15 that reached the
// discriminator (features and joints), about 1.6 % unreachable, the rest colliding with the
// box or in a later subset. `part`: the trial's part (0: none, so no candidate is packed).
binpick::storage::TrialRecord PickTrial(Rng& rng, bool with_depth, int64_t part) {
  using namespace binpick;
  static const std::vector<core::GraspRecord> kGrasps = BenchGrasps();
  storage::TrialRecord t;
  t.source = storage::TrialSource::kSimulated;
  t.seed = rng();
  if (part != 0) t.part_id = part;
  if (with_depth) t.depth = BinDepth(rng);
  std::vector<core::Pose> accepted;
  for (int i = 0; i < 9; ++i) {
    storage::PartPoseRecord pose;
    if (part != 0) pose.part_id = part;
    pose.error = 0.003;
    pose.X_WO.linear() = Eigen::AngleAxisd(core::UniformReal(rng, 0, 6.28),
                                           Eigen::Vector3d(0.3, 0.2, 1).normalized())
                             .toRotationMatrix();
    pose.X_WO.translation() = Eigen::Vector3d(core::UniformReal(rng, -0.08, 0.08),
                                              core::UniformReal(rng, -0.05, 0.05), 0.02);
    pose.X_WO_true = pose.X_WO;
    pose.accepted = i < 7;
    if (pose.accepted) accepted.push_back(pose.X_WO);
    t.poses.push_back(pose);
  }
  const std::vector<core::GraspCandidate> made =
      core::MakeCandidates(kGrasps, accepted, core::GripperModel{});
  for (std::size_t i = 0; i < made.size(); ++i) {
    storage::CandidateRecord c;
    c.object = made[i].object;
    c.grasp = made[i].grasp;
    c.grasp_W = made[i].grasp_W;
    c.stability = made[i].stability;
    c.subset = static_cast<int>(core::UniformIndex(rng, 8));
    const double u = core::UniformUnit(rng);
    if (i <= 15) {
      c.fate = i == 0 ? core::CandidateFate::kChosen : core::CandidateFate::kLowerIndex;
      c.reachable = true;
      core::SweptVolumeFeatures f;
      f.histogram.assign(25, 0);
      for (int& h : f.histogram) h = static_cast<int>(core::UniformIndex(rng, 12));
      f.n = 0;
      for (int h : f.histogram) f.n += h;
      f.sum_h = 0.02 * f.n;
      f.sum_d = 0.004 * f.n;
      c.features = f;
      for (int k = 0; k < 6; ++k) c.joints.push_back(core::UniformReal(rng, -3, 3));
    } else if (u < 0.016) {
      c.fate = core::CandidateFate::kUnreachable;
    } else if (u < 0.46) {
      c.fate = core::CandidateFate::kCollidesWithBox;
      c.reachable = true;
    } else {
      c.fate = core::CandidateFate::kLaterSubset;
    }
    t.candidates.push_back(std::move(c));
  }
  t.chosen_candidate = 0;
  t.executed_grasp = t.candidates[0].grasp_W;
  t.features = t.candidates[0].features;
  t.outcome =
      core::UniformUnit(rng) < 0.6 ? storage::Outcome::kSuccess : storage::Outcome::kFailure;
  t.label = storage::LabelOf(t.outcome);
  return t;
}

// where a stage's store lives: a file in the bench's folder, or a database of the cluster
struct Where {
  std::filesystem::path dir;
  std::string postgres;  // the cluster's admin URL; empty: SQLite
  std::string Of(const std::string& name) const {
    if (postgres.empty()) return (dir / (name + ".db")).string();
    const std::size_t at = postgres.find("/postgres");
    return postgres.substr(0, at) + "/binpick_bench_" + name + postgres.substr(at + 9);
  }
  const char* Engine() const { return postgres.empty() ? "sqlite" : "postgres"; }
};

void Admin(const std::string& url, const std::string& sql) {
  PGconn* c = PQconnectdb(url.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  if (PQresultStatus(r) != PGRES_COMMAND_OK) {
    std::fprintf(stderr, "%s: %s", sql.c_str(), PQerrorMessage(c));
    std::exit(1);
  }
  PQclear(r);
  PQfinish(c);
}

// the bytes of the bench database `name` on the cluster (pg_database_size)
double PostgresBytes(const Where& w, const std::string& name) {
  PGconn* c = PQconnectdb(w.postgres.c_str());
  PGresult* r = PQexec(c, ("SELECT pg_database_size('binpick_bench_" + name + "')").c_str());
  const double bytes = PQresultStatus(r) == PGRES_TUPLES_OK ? std::atof(PQgetvalue(r, 0, 0)) : 0.0;
  PQclear(r);
  PQfinish(c);
  return bytes;
}

std::unique_ptr<binpick::storage::Store> Fresh(const Where& w, const std::string& name) {
  const std::string path = w.Of(name);
  if (w.postgres.empty()) {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  } else {
    Admin(w.postgres, "DROP DATABASE IF EXISTS binpick_bench_" + name + " WITH (FORCE)");
    Admin(w.postgres, "CREATE DATABASE binpick_bench_" + name);
  }
  auto store = binpick::storage::Store::Open(path, binpick::storage::Store::Mode::kCreate);
  if (!store) {
    std::fprintf(stderr, "%s\n", store.error().c_str());
    std::exit(1);
  }
  return std::move(store).value();
}

std::uintmax_t SizeOnDisk(const std::filesystem::path& path) {
  std::uintmax_t total = 0;
  for (const char* suffix : {"", "-wal"}) {
    std::error_code ec;
    const auto s = std::filesystem::file_size(path.string() + suffix, ec);
    if (!ec) total += s;
  }
  return total;
}

void Run(const Where& where, int count) {
  Rng rng(2026);
  std::printf("--- %s\n", where.Engine());
  // 1. writing 1,000 trials with depth images, one transaction each, as the cell does
  {
    const std::string path = where.Of("depth");
    auto store = Fresh(where, "depth");
    const int64_t part = AddBenchPart(*store);
    // the scenes are made beforehand: only the store's work is timed
    std::vector<binpick::storage::TrialRecord> trials;
    for (int i = 0; i < count; ++i) trials.push_back(PickTrial(rng, true, part));
    // the parts of the cost: the PNG encoding alone, and the rows alone
    {
      const auto t0 = Clock::now();
      const int sample = std::min(100, count);
      for (int i = 0; i < sample; ++i) binpick::storage::EncodeDepthPng(*trials[i].depth);
      std::printf("  encode one 640x480 depth PNG: %.2f ms (mean of %d)\n",
                  Ms(Clock::now() - t0) / sample, sample);
      auto rows_only = Fresh(where, "rows");
      AddBenchPart(*rows_only);
      const auto t1 = Clock::now();
      for (int i = 0; i < sample; ++i) {
        binpick::storage::TrialRecord t = trials[i];
        t.depth.reset();
        rows_only->AddTrial(t);
      }
      std::printf("  write one trial's rows without sensor data: %.2f ms (mean of %d)\n",
                  Ms(Clock::now() - t1) / sample, sample);
      // the same trials with every candidate a row, as stores before schema 13 held them (a
      // trial without a part has no grasps to rebuild candidates from)
      const std::string unpacked_path = where.Of("unpacked");
      auto unpacked = Fresh(where, "unpacked");
      const double empty_bytes = where.postgres.empty() ? 0 : PostgresBytes(where, "unpacked");
      const auto t2 = Clock::now();
      for (int i = 0; i < sample; ++i) {
        binpick::storage::TrialRecord t = trials[i];
        t.part_id.reset();
        for (auto& p : t.poses) p.part_id.reset();
        unpacked->AddTrial(t);
      }
      const double unpacked_ms = Ms(Clock::now() - t2) / sample;
      unpacked.reset();
      std::printf("  the same trials with every candidate a row: %.1f ms/trial", unpacked_ms);
      const double bytes = where.postgres.empty() ? static_cast<double>(SizeOnDisk(unpacked_path))
                                                  : PostgresBytes(where, "unpacked") - empty_bytes;
      std::printf(", %.0f KB/trial on disk (mean of %d)\n", bytes / sample / 1024.0, sample);
    }
    const double empty_bytes = where.postgres.empty() ? 0 : PostgresBytes(where, "depth");
    const auto start = Clock::now();
    for (const auto& t : trials) store->AddTrial(t);
    const double ms = Ms(Clock::now() - start);
    store.reset();  // checkpoints the WAL into the file
    std::printf("write %d trials (640x480 depth, 7,000 candidates each): %.2f s, %.1f ms/trial",
                count, ms / 1000, ms / count);
    const double bytes = where.postgres.empty() ? static_cast<double>(SizeOnDisk(path))
                                                : PostgresBytes(where, "depth") - empty_bytes;
    std::printf(", %.0f KB/trial on disk\n", bytes / count / 1024.0);
    store =
        std::move(binpick::storage::Store::Open(path, binpick::storage::Store::Mode::kOpenExisting))
            .value();
    std::vector<double> loads;
    std::size_t points = 0;
    for (int i = 1; i <= 50; ++i) {
      const auto t0 = Clock::now();
      points = store->LoadCloud(1 + (i * 20) % count).value().size();
      loads.push_back(Ms(Clock::now() - t0));
    }
    std::printf(
        "load one trial's cloud (decode PNG, back-project %zu points): median %.2f ms of 50\n",
        points, Median(loads));
  }

  // 2. the same trials from 4 writer processes at once into one store, a quarter each
  {
    const int64_t part = AddBenchPart(*Fresh(where, "writers"));
    const std::string path = where.Of("writers");
    std::vector<binpick::storage::TrialRecord> trials;
    for (int i = 0; i < count / 4; ++i) trials.push_back(PickTrial(rng, true, part));
    const auto start = Clock::now();
    std::vector<pid_t> children;
    for (int w = 0; w < 4; ++w) {
      const pid_t child = ::fork();
      if (child == 0) {
        auto store =
            binpick::storage::Store::Open(path, binpick::storage::Store::Mode::kOpenExisting);
        if (!store) ::_exit(3);
        for (const auto& t : trials) store.value()->AddTrial(t);
        ::_exit(0);
      }
      children.push_back(child);
    }
    bool ok = true;
    for (pid_t c : children) {
      int status = 0;
      ::waitpid(c, &status, 0);
      ok = ok && WIFEXITED(status) && WEXITSTATUS(status) == 0;
    }
    const double ms = Ms(Clock::now() - start);
    auto store = binpick::storage::Store::Open(path, binpick::storage::Store::Mode::kOpenExisting);
    std::printf(
        "write %d trials from 4 writer processes at once (%d each): %.2f s, %.1f ms/trial%s "
        "(%lld trials stored)\n",
        4 * (count / 4), count / 4, ms / 1000, ms / (4 * (count / 4)),
        ok ? "" : ", A WRITER FAILED", static_cast<long long>(store.value()->TrialCount()));
  }

  // 3. listing and filtering 100,000 trials
  {
    auto store = Fresh(where, "list");
    std::vector<binpick::storage::TrialRecord> batch;
    std::vector<std::pair<int64_t, binpick::core::Prediction>> predictions;
    for (int i = 0; i < 100000; ++i) {
      binpick::storage::TrialRecord t;
      t.source = binpick::storage::TrialSource::kSimulated;
      t.outcome = binpick::core::UniformUnit(rng) < 0.6 ? binpick::storage::Outcome::kSuccess
                                                        : binpick::storage::Outcome::kFailure;
      t.label = binpick::storage::LabelOf(t.outcome);
      // a full trial row: executed grasp and its features, as the cell writes it
      t.executed_grasp = binpick::core::Grasp{binpick::core::Pose::Identity(), 0.06, 0.03};
      binpick::core::SweptVolumeFeatures f;
      f.histogram.assign(25, 0);
      for (int& h : f.histogram) h = static_cast<int>(binpick::core::UniformIndex(rng, 12));
      f.n = 100;
      f.sum_h = 1.5;
      f.sum_d = 0.3;
      t.features = f;
      batch.push_back(std::move(t));
      if (batch.size() == 10000) {
        for (int64_t id : store->AddTrials(batch)) {
          predictions.emplace_back(
              id, binpick::core::Prediction{binpick::core::UniformUnit(rng) < 0.5, 0.5});
        }
        batch.clear();
      }
    }
    binpick::storage::ModelRecord m;
    m.kind = binpick::core::ModelKind::kLinearSvm;
    m.params_json = "{}";
    m.cv_json = "{}";
    m.bytes = {1};
    const int64_t model = store->AddModel(m, {});
    store->AddPredictions(model, predictions);
    auto time = [&](const char* what, const binpick::storage::TrialFilter& f) {
      std::vector<double> runs;
      std::size_t rows = 0;
      for (int r = 0; r < 11; ++r) {
        const auto t0 = Clock::now();
        rows = store->ListTrials(f).size();
        runs.push_back(Ms(Clock::now() - t0));
      }
      std::printf("list %s of 100000 trials with predictions: %zu rows, median %.1f ms of 11\n",
                  what, rows, Median(runs));
    };
    time("all", {});
    binpick::storage::TrialFilter failures;
    failures.label = binpick::storage::Label::kFailure;
    time("label=failure", failures);
    binpick::storage::TrialFilter predicted;
    predicted.predicted_success = true;
    time("predicted=success", predicted);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Where where;
  where.dir = argc > 1 ? argv[1] : std::filesystem::temp_directory_path() / "binpick_store_bench";
  std::filesystem::create_directories(where.dir);
  const int count = argc > 2 ? std::atoi(argv[2]) : 1000;
  Run(where, count);
  if (argc > 3) {
    where.postgres = argv[3];
    Run(where, count);
  }
  return 0;
}
