// The store across back ends: copies between SQLite and PostgreSQL, concurrent relabels, and
// what a PostgreSQL store refuses (other databases, newer schemas, wrong passwords, lost servers).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/random.h"
#include "storage/store.h"
#include "tests/storage/store_fixtures.h"

namespace binpick::storage {
namespace {

using namespace store_testing;  // NOLINT(google-build-using-namespace)
using binpick::testing::PostgresAdminUrl;
using binpick::testing::PostgresExec;
using binpick::testing::TestDatabase;

std::unique_ptr<Store> MustOpen(const std::string& where, Store::Mode mode) {
  auto s = Store::Open(where, mode);
  EXPECT_TRUE(s) << s.error();
  return s ? std::move(s).value() : nullptr;
}

// runs body(w) in `n` child processes at once, each exiting with what it returns; checks that
// each exited with 0
void RunInChildren(int n, const std::function<int(int)>& body) {
  std::vector<pid_t> children;
  for (int w = 0; w < n; ++w) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) ::_exit(body(w));
    children.push_back(child);
  }
  for (pid_t c : children) {
    int status = 0;
    ::waitpid(c, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
}

// a store with everything a store holds: a part with its grasp database, a gripper, trials
// with depth images, a model with its training set and predictions, and a label history with an
// undo and a redo
void FillStore(Store& store) {
  core::Rng rng(11);
  const std::vector<uint8_t> mesh = {1, 2, 3, 0, 255};
  const int64_t part = store.AddPart("bracket", "stl", mesh);
  core::GraspRecord g;
  g.X_OG = SomePose(0.3);
  g.finger_joint_angles = {0.1, 0.2};
  g.stability = 0.75;
  store.SetGraspDatabase(part, {g, g});
  std::vector<int64_t> ids;
  for (int i = 0; i < 3; ++i) {
    TrialRecord t = FullTrial(rng);
    t.part_id = part;
    ids.push_back(store.AddTrial(t));
  }
  ASSERT_TRUE(store.Relabel(ids[1], Label::kSuccess, "ana", "looked again"));
  ASSERT_TRUE(store.Relabel(ids[1], Label::kFailure, "ben", ""));
  ASSERT_TRUE(store.Undo(ids[1], "ben"));
  ASSERT_TRUE(store.Redo(ids[1], "ana"));
  ModelRecord m;
  m.kind = core::ModelKind::kRandomForest;
  m.params_json = R"({"trees":10})";
  m.cv_json = "{}";
  m.bytes = {9, 8, 7, 6, 0, 1};
  m.notes = "a note";
  const int64_t model =
      store.AddModel(m, {{ids[0], 0, Label::kFailure}, {ids[1], 4, Label::kFailure}});
  store.AddPredictions(model, {{ids[0], {true, 0.125}}, {ids[2], {false, -1.0 / 3.0}}});
}

TEST(StoreCopyTest, SqliteToPostgresToSqliteKeepsEveryRowAndId) {
  binpick::testing::TestDir dir("binpick_copy_");
  TestDatabase db;
  const std::string a = (dir.path() / "a.db").string();
  const std::string c = (dir.path() / "c.db").string();
  auto sa = MustOpen(a, Store::Mode::kCreate);
  FillStore(*sa);
  // and a trial whose candidates the part's grasps rebuild: one pack (docs/storage.md#candidates)
  core::Rng rng(5);
  TrialRecord packed = FullTrial(rng);
  packed.part_id = 1;
  std::vector<core::Pose> poses;
  for (PartPoseRecord& p : packed.poses) {
    p.part_id = 1;
    poses.push_back(p.X_WO);
  }
  packed.candidates.clear();
  for (const core::GraspCandidate& m :
       core::MakeCandidates(sa->LoadGraspDatabase(1), poses, core::GripperModel{})) {
    CandidateRecord k;
    k.object = m.object;
    k.grasp = m.grasp;
    k.grasp_W = m.grasp_W;
    k.stability = m.stability;
    k.fate = core::CandidateFate::kLaterSubset;
    packed.candidates.push_back(k);
  }
  packed.candidates[0].fate = core::CandidateFate::kChosen;
  packed.candidates[0].features = SomeFeatures(4);
  packed.chosen_candidate = 0;
  packed.executed_grasp = packed.candidates[0].grasp_W;
  packed.features = packed.candidates[0].features;
  const int64_t packed_id = sa->AddTrial(packed);
  auto sb = MustOpen(db.url(), Store::Mode::kCreate);
  auto sc = MustOpen(c, Store::Mode::kCreate);
  std::vector<std::string> tables;
  const auto to_pg =
      sb->CopyFrom(*sa, [&](std::string_view t, int64_t) { tables.emplace_back(t); });
  ASSERT_TRUE(to_pg) << to_pg.error();
  ASSERT_TRUE(sc->CopyFrom(*sb));
  EXPECT_FALSE(tables.empty());
  EXPECT_EQ(sa->ContentDigest(), sb->ContentDigest());
  EXPECT_EQ(sa->ContentDigest(), sc->ContentDigest());
  // what the digest stands for, read back through the store on each side
  const auto want = sa->LoadTrial(packed_id, false);
  ASSERT_TRUE(want);
  ASSERT_EQ(want->candidates.size(), 4u);
  for (Store* s : {sb.get(), sc.get()}) {
    EXPECT_EQ(s->TrialCount(), 4);
    const auto got = s->LoadTrial(packed_id, false);
    ASSERT_TRUE(got);
    ASSERT_EQ(got->candidates.size(), want->candidates.size());
    for (std::size_t i = 0; i < want->candidates.size(); ++i) {
      EXPECT_EQ(got->candidates[i].fate, want->candidates[i].fate);
      EXPECT_EQ(got->candidates[i].grasp_W.X_WG.matrix(),
                want->candidates[i].grasp_W.X_WG.matrix());
    }
    const auto h = s->History(2);
    ASSERT_EQ(h.size(), 5u);
    EXPECT_EQ(h[1].changed_by, "ana");
    EXPECT_EQ(h[3].undoes, h[2].id);
    EXPECT_EQ(h[2].undone_by, h[3].id);
    EXPECT_EQ(h[4].redoes, h[3].id);
    const auto models = s->ListModels(true);
    ASSERT_EQ(models.size(), 1u);
    EXPECT_EQ(models[0].bytes, (std::vector<uint8_t>{9, 8, 7, 6, 0, 1}));
    EXPECT_EQ(models[0].training_digest, sa->ListModels()[0].training_digest);
    const auto p = s->Predictions(models[0].id);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p[1].second.score, -1.0 / 3.0);  // bit for bit
    const auto t = s->LoadTrial(1);
    ASSERT_TRUE(t && t->depth);
    EXPECT_EQ(t->depth->depth, sa->LoadTrial(1)->depth->depth);
    EXPECT_TRUE(s->CheckIntegrity());
  }
  // ids continue after the copied ones on both back ends
  EXPECT_EQ(sb->AddTrial(FullTrial(rng)), 5);
  EXPECT_EQ(sc->AddTrial(FullTrial(rng)), 5);
  EXPECT_NE(sb->ContentDigest(), sa->ContentDigest());
}

TEST(StoreCopyTest, IntoAStoreThatHoldsTrialsIsRefusedAndChangesNothing) {
  binpick::testing::TestDir dir("binpick_copy_");
  TestDatabase db;
  auto src = MustOpen((dir.path() / "a.db").string(), Store::Mode::kCreate);
  FillStore(*src);
  auto dst = MustOpen(db.url(), Store::Mode::kCreate);
  core::Rng rng(5);
  dst->AddTrial(FullTrial(rng));
  const std::string before = dst->ContentDigest();
  const auto r = dst->CopyFrom(*src);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("not empty"), std::string::npos) << r.error();
  EXPECT_EQ(dst->ContentDigest(), before);
}

// the column names of every table of a store file, and of a store on PostgreSQL
std::set<std::string> SqliteColumns(const std::string& file) {
  const auto rows = binpick::testing::SqliteRows(
      file,
      "SELECT m.name || '.' || c.name FROM sqlite_schema m, pragma_table_info(m.name) c "
      "WHERE m.type IN ('table', 'view')");
  return {rows.begin(), rows.end()};
}
std::set<std::string> PostgresColumns(const std::string& url) {
  const auto rows = binpick::testing::PostgresRows(
      url,
      "SELECT table_name || '.' || column_name FROM information_schema.columns "
      "WHERE table_schema = current_schema()");
  return {rows.begin(), rows.end()};
}

TEST(PostgresStoreTest, HasTheSameTablesAndColumnsAsAStoreFile) {
  binpick::testing::TestDir dir("binpick_pgschema_");
  TestDatabase db;
  const std::string file = (dir.path() / "s.db").string();
  MustOpen(file, Store::Mode::kCreate);
  MustOpen(db.url(), Store::Mode::kCreate);
  const auto lite = SqliteColumns(file);
  EXPECT_GT(lite.size(), 150u);
  EXPECT_EQ(lite, PostgresColumns(db.url()));
}

TEST(PostgresStoreTest, RefusesEmptyAndForeignDatabasesAndNewerSchemasAndChangesNothing) {
  TestDatabase empty;
  auto r = Store::Open(empty.url(), Store::Mode::kOpenExisting);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("is empty"), std::string::npos) << r.error();

  TestDatabase foreign;
  ASSERT_EQ(PostgresExec(foreign.url(), "CREATE TABLE orders (id int)"), "");
  r = Store::Open(foreign.url(), Store::Mode::kCreate);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("other tables"), std::string::npos) << r.error();

  TestDatabase newer;
  MustOpen(newer.url(), Store::Mode::kCreate);
  ASSERT_EQ(PostgresExec(newer.url(), "UPDATE store_info SET value = '" +
                                          std::to_string(kSchemaVersion + 1) +
                                          "' WHERE key = 'schema_version'"),
            "");
  r = Store::Open(newer.url(), Store::Mode::kOpenExisting);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("newer than this binpick reads"), std::string::npos) << r.error();
  EXPECT_EQ(binpick::testing::PostgresValue(
                newer.url(), "SELECT value FROM store_info WHERE key = 'schema_version'"),
            std::to_string(kSchemaVersion + 1));
}

TEST(PostgresStoreTest, AVersionSixStoreIsMigratedToCollectionJobsWithItsTrialsKept) {
  TestDatabase db;
  core::Rng rng(13);
  MustOpen(db.url(), Store::Mode::kCreate)->AddTrial(FullTrial(rng));
  // the store as schema 6 left it
  ASSERT_EQ(PostgresExec(db.url(),
                         "DROP TABLE candidate_packs; ALTER TABLE parts DROP COLUMN model_json; "
                         "DROP INDEX trials_bin; ALTER TABLE trials DROP COLUMN bin_id; "
                         "DROP TABLE bins; "
                         "ALTER TABLE trials DROP COLUMN cell_id, DROP COLUMN true_outcome, "
                         "DROP COLUMN outcome_sensor, DROP COLUMN sensed_opening, DROP COLUMN "
                         "sensed_mass, DROP COLUMN sensor_margin; DROP TABLE cells; "
                         "DROP TABLE job_piles; DROP TABLE jobs; ALTER TABLE part_poses "
                         "DROP COLUMN violations, DROP COLUMN outside, DROP COLUMN "
                         "rejected_by; UPDATE store_info SET value = '6' WHERE key = "
                         "'schema_version'"),
            "");
  auto store = MustOpen(db.url(), Store::Mode::kOpenExisting);
  EXPECT_EQ(binpick::testing::PostgresValue(
                db.url(), "SELECT value FROM store_info WHERE key = 'schema_version'"),
            std::to_string(kSchemaVersion));
  EXPECT_EQ(store->TrialCount(), 1);
  ASSERT_TRUE(store->StartJob("after", "{}", 1));
  EXPECT_EQ(store->ClaimPile("after", "me", 60).pile, 0);
}

TEST(PostgresStoreTest, AWrongPasswordOrAServerThatIsDownIsOneLineWithoutThePassword) {
  TestDatabase db;
  MustOpen(db.url(), Store::Mode::kCreate);
  // the cluster's role binpick_pw must give its password (scripts/pg-cluster.sh)
  std::string url = db.url();
  url.replace(url.find("user=binpick"), 12, "user=binpick_pw&password=not-the-secret-42");
  auto r = Store::Open(url, Store::Mode::kOpenExisting);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("password authentication failed"), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find("not-the-secret-42"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("password=***"), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();

  r = Store::Open("postgresql://binpick:hunter2@/db?host=/nonexistent-socket-dir&port=5999",
                  Store::Mode::kOpenExisting);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("cannot connect to store postgresql://binpick:***@/db"),
            std::string::npos)
      << r.error();
  EXPECT_EQ(r.error().find("hunter2"), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
}

TEST(PostgresStoreTest, AConnectionLostMidWriteThrowsAndLeavesNoPartialTrial) {
  TestDatabase db;
  auto store = MustOpen(db.url(), Store::Mode::kCreate);
  core::Rng rng(6);
  store->AddTrial(FullTrial(rng));
  // the server ends this store's session, as a restart would
  ASSERT_EQ(PostgresExec(db.url(),
                         "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE "
                         "datname = '" +
                             db.name() + "' AND pid <> pg_backend_pid()"),
            "");
  try {
    store->AddTrial(FullTrial(rng));
    ADD_FAILURE() << "a write on a lost connection succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("connection"), std::string::npos) << e.what();
  }
  auto again = MustOpen(db.url(), Store::Mode::kOpenExisting);
  EXPECT_EQ(again->TrialCount(), 1);
  EXPECT_TRUE(again->CheckIntegrity());
}

TEST(StoreLocationTest, PasswordsAreMaskedWhereverAUrlIsShown) {
  EXPECT_EQ(ShownLocation("postgresql://ana:s3cret@db.lab:5432/picks"),
            "postgresql://ana:***@db.lab:5432/picks");
  EXPECT_EQ(ShownLocation("cannot use postgres://u:p@h/d?password=x&sslmode=require: down"),
            "cannot use postgres://u:***@h/d?password=***&sslmode=require: down");
  EXPECT_EQ(ShownLocation("postgresql://ana@db.lab/picks"), "postgresql://ana@db.lab/picks");
  EXPECT_EQ(ShownLocation("/data/store.db"), "/data/store.db");
  EXPECT_TRUE(IsStoreUrl("postgresql://x/y"));
  EXPECT_FALSE(IsStoreUrl("store.db"));
}

TEST_P(AnyStoreTest, ARelabelOnAStaleVersionIsAConflictThatNamesTheCurrentLabel) {
  auto mine = Create();
  core::Rng rng(7);
  const int64_t id = mine->AddTrial(FullTrial(rng));
  const int seen = mine->LoadTrial(id, false)->label_version;
  auto theirs = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  ASSERT_TRUE(theirs->Relabel(id, Label::kSuccess, "ben", "", seen));
  const auto r = mine->Relabel(id, Label::kUnlabelled, "ana", "", seen);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("conflict"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("by ben"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("now 'success' at version 1"), std::string::npos) << r.error();
  EXPECT_EQ(mine->History(id).size(), 2u);
  EXPECT_EQ(mine->LoadTrial(id, false)->label, Label::kSuccess);
  ASSERT_TRUE(mine->Relabel(id, Label::kUnlabelled, "ana", "", 1));
}

TEST_P(AnyStoreTest, TwoProcessesRelabellingOneTrialLoseNoChange) {
  core::Rng rng(8);
  const int64_t id = Create()->AddTrial(FullTrial(rng));
  constexpr int kEach = 30;
  RunInChildren(2, [&](int w) {
    auto s = Store::Open(path_, Store::Mode::kOpenExisting);
    if (!s) return 3;
    for (int i = 0; i < kEach; ++i) {
      const Label l = (i + w) % 2 ? Label::kSuccess : Label::kFailure;
      if (!s.value()->Relabel(id, l, "writer " + std::to_string(w), std::to_string(i))) return 4;
    }
    return 0;
  });
  auto s = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  const auto h = s->History(id);
  ASSERT_EQ(h.size(), 2u * kEach + 1);
  for (std::size_t v = 0; v < h.size(); ++v) {
    EXPECT_EQ(h[v].version, static_cast<int>(v));
    if (v > 0) {
      EXPECT_EQ(h[v].old_label, h[v - 1].new_label) << "version " << v;
    }
  }
  EXPECT_EQ(s->LoadTrial(id, false)->label_version, 2 * kEach);
}

TEST_P(AnyStoreTest, AJobsPilesAreClaimedOnceAndALapsedClaimIsTakenOverWithoutDuplicates) {
  auto a = Create();
  auto b = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  ASSERT_TRUE(a->StartJob("j", R"({"seed":1})", 3));
  const auto same = b->StartJob("j", R"({"seed":1})", 3);  // a second collector joins
  ASSERT_TRUE(same) << same.error();
  EXPECT_EQ(same.value().pending, 3);
  const auto other = b->StartJob("j", R"({"seed":2})", 3);
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().find(R"({"seed":1})"), std::string::npos) << other.error();
  EXPECT_THROW(a->StartJob("k", "{}", 0), std::invalid_argument);

  EXPECT_EQ(a->ClaimPile("j", "a", 60).pile, 0);
  EXPECT_EQ(b->ClaimPile("j", "b", 60).pile, 1);
  const PileClaim lapsing = a->ClaimPile("j", "a", -1);  // a claim that has lapsed already
  EXPECT_EQ(lapsing.pile, 2);
  const PileClaim taken = b->ClaimPile("j", "b", 60);
  ASSERT_EQ(taken.kind, PileClaim::Kind::kClaimed);
  EXPECT_EQ(taken.pile, 2);
  EXPECT_EQ(a->ClaimPile("j", "a", 60).kind, PileClaim::Kind::kWait);  // 3 claimed, none done

  core::Rng rng(12);
  const std::vector<TrialRecord> two = {FullTrial(rng), FullTrial(rng)};
  EXPECT_FALSE(a->CompletePile("j", 2, "a", two));  // b holds it now: nothing written
  EXPECT_EQ(a->TrialCount(), 0);
  const auto ids = b->CompletePile("j", 2, "b", two);
  ASSERT_TRUE(ids);
  EXPECT_EQ(ids->size(), 2u);
  ASSERT_TRUE(a->CompletePile("j", 0, "a", {FullTrial(rng)}));
  ASSERT_TRUE(b->CompletePile("j", 1, "b", {}));   // a pile with nothing to pick
  EXPECT_FALSE(b->CompletePile("j", 1, "b", {}));  // done once only
  EXPECT_EQ(a->ClaimPile("j", "a", 60).kind, PileClaim::Kind::kDone);
  const JobStatus st = *a->Job("j");
  EXPECT_EQ(st.done, 3);
  EXPECT_EQ(st.trials, 3);
  EXPECT_EQ(st.reclaimed, 1);
  EXPECT_EQ(a->TrialCount(), 3);
  EXPECT_FALSE(a->Job("nope"));

  // a stopped collector gives its claims back at once
  ASSERT_TRUE(a->StartJob("k", "{}", 1));
  EXPECT_EQ(a->ClaimPile("k", "a", 600).pile, 0);
  a->ReleaseClaims("k", "a");
  EXPECT_EQ(b->ClaimPile("k", "b", 600).pile, 0);
}

TEST_P(AnyStoreTest, CollectorsStartingOneJobAtTheSameMomentAllJoinIt) {
  Create();
  constexpr int kCollectors = 6;
  constexpr int kPiles = 40;
  // every child opens its connection first, then all start the job at one moment of the
  // machine's monotonic clock: their transactions overlap
  const auto go = std::chrono::steady_clock::now() + std::chrono::milliseconds(800);
  RunInChildren(kCollectors, [&](int) {
    auto s = Store::Open(path_, Store::Mode::kOpenExisting);
    if (!s) return 3;
    std::this_thread::sleep_until(go);
    try {
      const auto started = s.value()->StartJob("together", R"({"seed":3})", kPiles);
      if (!started) return 4;
      return started.value().done == 0 && started.value().claimed == 0 ? 0 : 5;
    } catch (const std::exception&) {
      return 6;  // a collector that lost the race to create the job must join it instead
    }
  });
  auto s = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  const JobStatus st = *s->Job("together");
  EXPECT_EQ(st.piles, kPiles);  // the piles were made once
  EXPECT_EQ(st.pending, kPiles);
}

TEST_P(AnyStoreTest, CollectorsAddingOnePartAtTheSameMomentGetOneRowWithItsGrasps) {
  Create();
  constexpr int kCollectors = 6;
  core::GraspRecord g;
  g.X_OG = SomePose(0.2);
  g.finger_joint_angles = {0.1, 0.2};
  g.stability = 0.5;
  const std::vector<core::GraspRecord> grasps(3, g);
  const std::vector<uint8_t> mesh = {4, 5, 6};
  const auto go = std::chrono::steady_clock::now() + std::chrono::milliseconds(800);
  RunInChildren(kCollectors, [&](int) {
    auto s = Store::Open(path_, Store::Mode::kOpenExisting);
    if (!s) return 3;
    std::this_thread::sleep_until(go);
    try {
      const int64_t id = s.value()->EnsurePart("bracket", "stl", mesh, grasps);
      // whoever added it, the part is there with its whole grasp database
      return s.value()->LoadGraspDatabase(id).size() == grasps.size() ? 0 : 4;
    } catch (const std::exception&) {
      return 6;  // a collector that lost the race to add the part must get its id instead
    }
  });
  auto s = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  const auto parts = s->Parts();
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].second, "bracket");
  EXPECT_EQ(s->LoadGraspDatabase(parts[0].first).size(), grasps.size());
}

TEST_P(AnyStoreTest, FourProcessesClaimingAtOnceDoEveryPileExactlyOnce) {
  constexpr int kPiles = 24;
  ASSERT_TRUE(Create()->StartJob("many", "{}", kPiles));
  RunInChildren(4, [&](int w) {
    auto s = Store::Open(path_, Store::Mode::kOpenExisting);
    if (!s) return 3;
    core::Rng rng(20 + w);
    const std::string me = "worker " + std::to_string(w);
    for (bool first = true;; first = false) {
      const PileClaim c = s.value()->ClaimPile("many", me, 60);
      if (c.kind != PileClaim::Kind::kClaimed) return 0;
      // Each worker holds its first claim until all four hold one, so the
      // piles are shared out by construction rather than by timing.
      // No pile is done before that, so claimed + done reaches 4 just then and stays there.
      for (int tries = 0; first; ++tries) {
        const JobStatus st = *s.value()->Job("many");
        if (st.claimed + st.done >= 4) break;
        if (tries == 3000) return 5;  // 30 s
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      TrialRecord t = FullTrial(rng);
      t.pile_seed = static_cast<uint64_t>(c.pile);
      t.source_detail = me;
      if (!s.value()->CompletePile("many", c.pile, me, {t})) return 4;
    }
  });
  auto s = MustOpen(path_.string(), Store::Mode::kOpenExisting);
  const JobStatus st = *s->Job("many");
  EXPECT_EQ(st.done, kPiles);
  EXPECT_EQ(st.reclaimed, 0);
  EXPECT_EQ(s->TrialCount(), kPiles);
  std::set<uint64_t> piles;
  std::set<std::string> workers;
  for (int64_t id = 1; id <= kPiles; ++id) {
    const auto t = s->LoadTrial(id, false);
    ASSERT_TRUE(t && t->pile_seed);
    piles.insert(*t->pile_seed);
    workers.insert(t->source_detail);
  }
  EXPECT_EQ(piles.size(), static_cast<std::size_t>(kPiles));  // each pile once
  EXPECT_EQ(workers.size(), 4u);  // shared out: each held one pile while the others claimed
}

}  // namespace
}  // namespace binpick::storage
