#include "storage/store.h"

#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include "core/random.h"
#include "storage/codecs.h"
#include "storage/schema.h"
#include "tests/storage/store_fixtures.h"

namespace binpick::storage {
namespace {

using namespace store_testing;  // NOLINT(google-build-using-namespace)

INSTANTIATE_TEST_SUITE_P(BackEnds, AnyStoreTest,
                         ::testing::Values(BackEnd::kSqlite, BackEnd::kPostgres),
                         [](const ::testing::TestParamInfo<BackEnd>& p) {
                           return p.param == BackEnd::kSqlite ? "Sqlite" : "Postgres";
                         });

void ExpectPoseEq(const core::Pose& a, const core::Pose& b) {
  EXPECT_TRUE(a.translation().isApprox(b.translation(), 1e-12));
  EXPECT_TRUE(a.linear().isApprox(b.linear(), 1e-12));
}

TEST_P(AnyStoreTest, TrialRoundTripKeepsEveryField) {
  auto store = Create();
  core::Rng rng(1);
  const TrialRecord in = FullTrial(rng);
  const int64_t id = store->AddTrial(in);
  const auto out = store->LoadTrial(id);
  ASSERT_TRUE(out);
  EXPECT_EQ(out->source, TrialSource::kSimulated);
  EXPECT_EQ(out->source_detail, "sim cell");
  EXPECT_EQ(out->seed, in.seed);
  ASSERT_TRUE(out->depth);
  EXPECT_EQ(out->depth->depth, in.depth->depth);  // lossless
  EXPECT_EQ(out->depth->camera.fx, in.depth->camera.fx);
  ExpectPoseEq(out->depth->X_WC, in.depth->X_WC);
  ASSERT_EQ(out->poses.size(), 2u);
  ExpectPoseEq(out->poses[0].X_WO, in.poses[0].X_WO);
  ASSERT_TRUE(out->poses[0].X_WO_true);
  ExpectPoseEq(*out->poses[0].X_WO_true, *in.poses[0].X_WO_true);
  EXPECT_FALSE(out->poses[1].X_WO_true);
  EXPECT_EQ(out->poses[1].error, 0.009);
  ASSERT_EQ(out->candidates.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& a = in.candidates[i];
    const auto& b = out->candidates[i];
    EXPECT_EQ(a.fate, b.fate);
    EXPECT_EQ(a.reachable, b.reachable);
    EXPECT_EQ(a.subset, b.subset);
    EXPECT_EQ(a.grasp_W.grasp_opening, b.grasp_W.grasp_opening);
    ExpectPoseEq(a.grasp_W.X_WG, b.grasp_W.X_WG);
    ASSERT_EQ(a.features.has_value(), b.features.has_value());
    if (a.features) {
      EXPECT_EQ(a.features->histogram, b.features->histogram);
      EXPECT_EQ(a.features->sum_h, b.features->sum_h);
      EXPECT_EQ(a.features->removed_as_target, b.features->removed_as_target);
    }
    ASSERT_EQ(a.prediction.has_value(), b.prediction.has_value());
  }
  EXPECT_EQ(out->candidates[1].prediction->score, -0.25);
  EXPECT_EQ(out->chosen_candidate, 0);
  ASSERT_TRUE(out->executed_grasp);
  ExpectPoseEq(out->executed_grasp->X_WG, in.executed_grasp->X_WG);
  EXPECT_EQ(out->features->n, in.features->n);
  EXPECT_EQ(out->outcome, Outcome::kFailure);
  EXPECT_EQ(out->label, Label::kFailure);
  ASSERT_EQ(out->contacts.size(), 3u);
  EXPECT_EQ(out->contacts[1].phase, "closing");
  EXPECT_EQ(out->contacts[1].finger, -1);
  EXPECT_EQ(out->contacts[2].finger, 0);  // the palm
  // the live pipeline's fields (schema 2)
  ASSERT_EQ(out->segments.size(), 2u);
  EXPECT_EQ(out->segments[0].indices, in.segments[0].indices);
  EXPECT_EQ(out->segments[1].indices, in.segments[1].indices);
  EXPECT_TRUE(out->segments[0].part_sized);
  EXPECT_FALSE(out->segments[1].part_sized);
  EXPECT_EQ(out->segments[1].centroid, in.segments[1].centroid);
  EXPECT_EQ(out->segments[0].extents, in.segments[0].extents);
  EXPECT_EQ(out->poses[0].segment, 0);
  EXPECT_EQ(out->poses[0].inlier_fraction, 0.97);
  EXPECT_TRUE(out->poses[0].accepted);
  EXPECT_FALSE(out->poses[1].accepted);
  EXPECT_FALSE(out->poses[1].segment);
  // what the gates judged (schema 8)
  EXPECT_EQ(out->poses[0].violations, 0.02);
  EXPECT_EQ(out->poses[0].outside, 0.0);
  ASSERT_TRUE(out->poses[0].rejected_by);
  EXPECT_TRUE(out->poses[0].rejected_by->empty());
  EXPECT_EQ(out->poses[1].violations, 0.25);
  EXPECT_EQ(out->poses[1].outside, 0.004);
  EXPECT_EQ(out->poses[1].rejected_by, in.poses[1].rejected_by);
  EXPECT_EQ(out->candidates[2].fate, core::CandidateFate::kCollidesWithBox);
  EXPECT_EQ(out->candidates[0].joints, in.candidates[0].joints);
  EXPECT_TRUE(out->candidates[1].joints.empty());
  EXPECT_EQ(out->mode, TrialMode::kDiscriminator);
  EXPECT_EQ(out->status, TrialStatus::kExecuted);
  EXPECT_EQ(out->pile_seed, 77u);
  EXPECT_EQ(out->pile_pick, 2);
  EXPECT_EQ(out->timings, in.timings);
  EXPECT_FALSE(out->model_id);
  EXPECT_TRUE(store->CheckIntegrity()) << store->CheckIntegrity().error();
  // without sensor data the rest is the same
  const auto light = store->LoadTrial(id, false);
  EXPECT_FALSE(light->depth);
  EXPECT_EQ(light->candidates.size(), 6u);
  EXPECT_FALSE(store->LoadTrial(id + 1));
}

TEST_P(AnyStoreTest, CloudComesBackFromDepthOrFromCompressedPoints) {
  auto store = Create();
  core::Rng rng(2);
  TrialRecord a = FullTrial(rng);
  const int64_t with_depth = store->AddTrial(a);
  const auto cloud = store->LoadCloud(with_depth);
  ASSERT_TRUE(cloud) << cloud.error();
  EXPECT_EQ(cloud.value(), core::DepthImageToCloud(*a.depth));
  // the floor of the depth image is 0.8 m below the camera: world z about 0
  int floor = 0;
  for (const auto& p : cloud.value()) floor += std::abs(p.z()) < 0.005;
  EXPECT_GT(floor, static_cast<int>(cloud.value().size() / 2));

  TrialRecord b;
  b.source = TrialSource::kImported;
  for (int i = 0; i < 1000; ++i)
    b.cloud.emplace_back(core::UniformReal(rng, -1, 1), 0.5f * i, 1e-3f * i);
  const int64_t with_points = store->AddTrial(b);
  EXPECT_EQ(store->LoadCloud(with_points).value(), b.cloud);
  EXPECT_FALSE(store->LoadCloud(999));
  TrialRecord nan_cloud;
  nan_cloud.cloud = {{NAN, 0, 0}};
  EXPECT_THROW(store->AddTrial(nan_cloud), std::invalid_argument);
}

TEST_P(AnyStoreTest, PartsGrippersAndGraspDatabases) {
  auto store = Create();
  const std::vector<uint8_t> mesh = {1, 2, 3, 4};
  const int64_t part = store->AddPart("bracket", "stl", mesh);
  EXPECT_EQ(store->FindPart("bracket"), part);
  EXPECT_FALSE(store->FindPart("tee"));
  EXPECT_EQ(store->PartMesh(part)->second, mesh);
  EXPECT_THROW(store->AddPart("bracket", "stl", mesh), std::invalid_argument);
  core::GripperModel g;
  g.finger_length = 0.05;
  const int64_t gid = store->AddGripper(g);
  EXPECT_EQ(store->LoadGripper(gid)->finger_length, 0.05);
  std::vector<core::GraspRecord> db;
  for (int i = 0; i < 172; ++i) db.push_back({SomePose(0.01 * i), {0.3, 0.31}, 1.0 / (i + 1)});
  store->SetGraspDatabase(part, db);
  const auto back = store->LoadGraspDatabase(part);
  ASSERT_EQ(back.size(), 172u);
  ExpectPoseEq(back[100].X_OG, db[100].X_OG);
  EXPECT_EQ(back[100].stability, db[100].stability);
  EXPECT_EQ(back[100].finger_joint_angles, db[100].finger_joint_angles);
  EXPECT_THROW(store->SetGraspDatabase(part + 5, db), std::invalid_argument);
  // EnsurePart: a part of that name is kept as it is; a new one comes with its grasps
  EXPECT_EQ(store->EnsurePart("bracket", "stl", std::vector<uint8_t>{9}, {}), part);
  EXPECT_EQ(store->LoadGraspDatabase(part).size(), 172u);
  EXPECT_EQ(store->PartMesh(part)->second, mesh);
  const int64_t tee = store->EnsurePart("tee", "ply", std::vector<uint8_t>{7, 8}, {db[0], db[1]});
  EXPECT_NE(tee, part);
  EXPECT_EQ(store->LoadGraspDatabase(tee).size(), 2u);
  EXPECT_THROW(store->EnsurePart("", "stl", mesh, {}), std::invalid_argument);
  EXPECT_THROW(store->EnsurePart("nut", "obj", mesh, {}), std::invalid_argument);
  EXPECT_FALSE(store->FindPart("nut"));
  const std::vector<std::pair<int64_t, std::string>> parts = {{part, "bracket"}, {tee, "tee"}};
  EXPECT_EQ(store->Parts(), parts);
  // a cell's description comes back field for field
  core::CellInfo cell;
  cell.name = "hironx@192.168.0.10";
  cell.simulated = false;
  cell.part = "flanged_shaft";
  cell.part_mesh_sha256 = std::string(64, 'e');
  cell.num_parts = 7;
  cell.bin = {0.3, 0.2, 0.1, 0.012, 0.008};
  cell.gripper = g;
  cell.camera = {1280, 720, 900.5, 901.25, 640.5, 360.25};
  cell.X_WC = SomePose(0.3);
  cell.digest = "d1";
  const int64_t cid = store->AddCell(cell);
  const auto back_cell = store->LoadCell(cid);
  ASSERT_TRUE(back_cell);
  EXPECT_EQ(back_cell->name, cell.name);
  EXPECT_FALSE(back_cell->simulated);
  EXPECT_EQ(back_cell->part, "flanged_shaft");
  EXPECT_EQ(back_cell->part_mesh_sha256, cell.part_mesh_sha256);
  EXPECT_EQ(back_cell->num_parts, 7);
  EXPECT_EQ(back_cell->bin.inner_y, 0.2);
  EXPECT_EQ(back_cell->bin.floor_thickness, 0.008);
  EXPECT_EQ(back_cell->gripper.finger_length, 0.05);
  EXPECT_EQ(back_cell->camera.fy, 901.25);
  EXPECT_EQ(back_cell->X_WC.matrix(), cell.X_WC.matrix());
  EXPECT_EQ(back_cell->digest, "d1");
  EXPECT_FALSE(store->LoadCell(cid + 1));
  cell.bin.inner_x = -1;
  EXPECT_THROW(store->AddCell(cell), std::invalid_argument);
  TrialRecord on_cell;
  on_cell.cell_id = cid + 9;  // unknown cell: refused whole
  EXPECT_THROW(store->AddTrial(on_cell), std::invalid_argument);
  on_cell.cell_id = cid;
  EXPECT_EQ(store->LoadTrial(store->AddTrial(on_cell), false)->cell_id, cid);
  TrialRecord t;
  t.part_id = part + 5;  // unknown part: the trial is refused whole
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  EXPECT_EQ(store->TrialCount(), 1);  // the trial on the stored cell only
}

TEST_P(AnyStoreTest, ModelsKeepTheirTrainingSetAndPredictionsNameTheirModel) {
  auto store = Create();
  std::vector<TrainingItem> items;
  for (int i = 0; i < 4; ++i) {
    TrialRecord t;
    t.outcome = i % 2 ? Outcome::kSuccess : Outcome::kFailure;
    t.label = LabelOf(t.outcome);
    t.features = SomeFeatures(i);
    const int64_t id = store->AddTrial(t);
    items.push_back({id, 0, t.label});
  }
  ModelRecord m;
  m.kind = core::ModelKind::kRandomForest;
  m.params_json = R"({"trees":200})";
  m.cv_json = "{}";
  m.bytes = {9, 8, 7};
  const int64_t mid = store->AddModel(m, items);
  const auto loaded = store->LoadModel(mid);
  ASSERT_TRUE(loaded);
  EXPECT_EQ(loaded->bytes, m.bytes);
  EXPECT_EQ(loaded->training_size, 4);
  EXPECT_EQ(loaded->training_digest, TrainingSetDigest(items));
  EXPECT_EQ(store->TrainingSet(mid).size(), 4u);
  store->AddPredictions(mid, {{items[0].trial_id, {true, 0.8}}, {items[1].trial_id, {false, 0.2}}});
  const auto t0 = store->LoadTrial(items[0].trial_id, false);
  ASSERT_EQ(t0->predictions.size(), 1u);
  EXPECT_EQ(t0->predictions[0].model_id, mid);
  EXPECT_EQ(t0->predictions[0].prediction.score, 0.8);
  TrialFilter yes;
  yes.predicted_success = true;
  const auto rows = store->ListTrials(yes);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].id, items[0].trial_id);
  // the model's predictions in trial order, and a listing without predictions
  const auto predictions = store->Predictions(mid);
  ASSERT_EQ(predictions.size(), 2u);
  EXPECT_EQ(predictions[0].first, items[0].trial_id);
  EXPECT_TRUE(predictions[0].second.success);
  EXPECT_EQ(predictions[1].second.score, 0.2);
  EXPECT_TRUE(store->Predictions(mid + 1).empty());
  TrialFilter bare;
  bare.with_predictions = false;
  for (const auto& r : store->ListTrials(bare)) EXPECT_FALSE(r.prediction);
  bare.predicted_success = true;
  EXPECT_THROW(store->ListTrials(bare), std::invalid_argument);
  // an unlabelled trial cannot be in a training set
  EXPECT_THROW(store->AddModel(m, {{items[0].trial_id, 0, Label::kUnlabelled}}),
               std::invalid_argument);
  EXPECT_EQ(store->ListModels().size(), 1u);
}

TEST_P(AnyStoreTest, DigestChangesWithAnyLabelVersion) {
  const std::vector<TrainingItem> a = {{1, 0, Label::kSuccess}, {2, 0, Label::kFailure}};
  std::vector<TrainingItem> b = {{2, 0, Label::kFailure}, {1, 0, Label::kSuccess}};
  EXPECT_EQ(TrainingSetDigest(a), TrainingSetDigest(b));  // order does not matter
  b[0].label_version = 1;
  EXPECT_NE(TrainingSetDigest(a), TrainingSetDigest(b));
  EXPECT_EQ(TrainingSetDigest(a).size(), 64u);
}

TEST_P(AnyStoreTest, FiltersByLabelOutcomeAndSource) {
  auto store = Create();
  for (int i = 0; i < 30; ++i) {
    TrialRecord t;
    t.source = i % 3 == 0 ? TrialSource::kReal : TrialSource::kSimulated;
    t.outcome = i % 2 ? Outcome::kSuccess : Outcome::kFailure;
    t.label = i % 5 == 0 ? Label::kUnlabelled : LabelOf(t.outcome);
    store->AddTrial(t);
  }
  TrialFilter f;
  f.label = Label::kUnlabelled;
  EXPECT_EQ(store->ListTrials(f).size(), 6u);
  f = {};
  f.outcome = Outcome::kSuccess;
  f.source = TrialSource::kReal;
  for (const auto& r : store->ListTrials(f)) {
    EXPECT_EQ(r.outcome, Outcome::kSuccess);
    EXPECT_EQ(r.source, TrialSource::kReal);
  }
  EXPECT_EQ(store->ListTrials(f).size(), 5u);  // i = 3, 9, 15, 21, 27
  f = {};
  f.predicted_success = true;
  EXPECT_THROW(store->ListTrials(f), std::invalid_argument);  // no model yet
}

TEST_P(AnyStoreTest, RelabelUndoRedoAgainstAReferenceModel) {
  auto store = Create();
  TrialRecord t;
  t.outcome = Outcome::kSuccess;
  t.label = Label::kSuccess;
  const int64_t id = store->AddTrial(t);
  // the reference: the current label and a stack of undoable (old, new) changes
  Label current = Label::kSuccess;
  std::vector<std::pair<Label, Label>> done;
  std::vector<std::pair<Label, Label>> undone;
  core::Rng rng(17);
  const Label labels[] = {Label::kSuccess, Label::kFailure, Label::kUnlabelled};
  int entries = 1;
  for (int step = 0; step < 300; ++step) {
    const uint64_t op = core::UniformIndex(rng, 4);
    if (op <= 1) {
      const Label next = labels[core::UniformIndex(rng, 3)];
      ASSERT_TRUE(store->Relabel(id, next, "tester", "step " + std::to_string(step)));
      done.emplace_back(current, next);
      undone.clear();
      current = next;
      ++entries;
    } else if (op == 2) {
      auto r = store->Undo(id, "tester");
      ASSERT_EQ(r.ok(), !done.empty()) << step;
      if (r) {
        current = done.back().first;
        undone.push_back(done.back());
        done.pop_back();
        ++entries;
      }
    } else {
      auto r = store->Redo(id, "tester");
      ASSERT_EQ(r.ok(), !undone.empty()) << step;
      if (r) {
        current = undone.back().second;
        done.push_back(undone.back());
        undone.pop_back();
        ++entries;
      }
    }
    ASSERT_EQ(store->LoadTrial(id, false)->label, current) << "step " << step;
  }
  const auto history = store->History(id);
  ASSERT_EQ(static_cast<int>(history.size()), entries);
  // versions are consecutive, each entry starts where the previous ended, nothing is lost
  for (std::size_t i = 1; i < history.size(); ++i) {
    EXPECT_EQ(history[i].version, static_cast<int>(i));
    EXPECT_EQ(*history[i].old_label, history[i - 1].new_label);
  }
  EXPECT_EQ(store->LoadTrial(id, false)->label_version, entries - 1);
  EXPECT_EQ(store->LoadTrial(id, false)->outcome, Outcome::kSuccess);  // the outcome never moves
  EXPECT_FALSE(store->Relabel(id + 1, Label::kFailure, "x", ""));
}

TEST_F(StoreTest, OpeningBadFilesIsAnErrorAndChangesNothing) {
  EXPECT_NE(Store::Open(path_, Store::Mode::kOpenExisting).error().find("no such store"),
            std::string::npos);
  // not SQLite
  const std::filesystem::path text = dir_ / "notes.txt";
  std::ofstream(text) << "hello";
  auto r = Store::Open(text, Store::Mode::kOpenExisting);
  EXPECT_NE(r.error().find("not a SQLite database"), std::string::npos);
  std::ifstream in(text);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "hello");
  // SQLite, but someone else's
  const std::filesystem::path other = dir_ / "other.db";
  sqlite3* db = nullptr;
  sqlite3_open(other.c_str(), &db);
  sqlite3_exec(db, "CREATE TABLE t (x)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_NE(Store::Open(other, Store::Mode::kOpenExisting).error().find("not a binpick store"),
            std::string::npos);
  // a truncated store
  { Create()->AddTrial(TrialRecord{}); }
  const std::filesystem::path cut = dir_ / "cut.db";
  {
    std::ifstream src(path_, std::ios::binary);
    std::string bytes(std::istreambuf_iterator<char>(src), {});
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, 100);
  }
  auto truncated = Store::Open(cut, Store::Mode::kOpenExisting);
  EXPECT_FALSE(truncated);
}

TEST_F(StoreTest, NewerSchemaIsRefusedAndTheFileLeftAlone) {
  { Create(); }
  sqlite3* db = nullptr;
  sqlite3_open(path_.c_str(), &db);
  const std::string newer = std::to_string(kSchemaVersion + 1);
  sqlite3_exec(db, ("PRAGMA user_version = " + newer).c_str(), nullptr, nullptr, nullptr);
  sqlite3_close(db);
  const auto before = std::filesystem::file_size(path_);
  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("schema version " + newer + ", newer"), std::string::npos) << r.error();
  EXPECT_EQ(std::filesystem::file_size(path_), before);
  sqlite3_open(path_.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr);
  sqlite3_step(s);
  EXPECT_EQ(sqlite3_column_int(s, 0), kSchemaVersion + 1);
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST_F(StoreTest, MigratesAVersionSixStoreToCollectionJobsWithItsTrialsKept) {
  core::Rng rng(6);
  const TrialRecord full = FullTrial(rng);
  {
    auto store = Create();
    store->AddTrial(full);
  }
  // the store as schema 6 left it: no job tables
  sqlite3* db = nullptr;
  sqlite3_open(path_.c_str(), &db);
  ASSERT_EQ(sqlite3_exec(db,
                         "DROP TABLE candidate_packs; ALTER TABLE parts DROP COLUMN model_json; "
                         "DROP INDEX trials_bin; ALTER TABLE trials DROP COLUMN bin_id; "
                         "DROP TABLE bins; "
                         "ALTER TABLE trials DROP COLUMN cell_id; DROP TABLE cells; "
                         "ALTER TABLE trials DROP COLUMN true_outcome; ALTER TABLE trials DROP "
                         "COLUMN outcome_sensor; ALTER TABLE trials DROP COLUMN sensed_opening; "
                         "ALTER TABLE trials DROP COLUMN sensed_mass; ALTER TABLE trials DROP "
                         "COLUMN sensor_margin; "
                         "DROP TABLE job_piles; DROP TABLE jobs; ALTER TABLE part_poses DROP "
                         "COLUMN violations; ALTER TABLE part_poses DROP COLUMN outside; ALTER "
                         "TABLE part_poses DROP COLUMN rejected_by; PRAGMA user_version = 6",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  auto store = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(store) << store.error();
  EXPECT_EQ(store.value()->TrialCount(), 1);
  EXPECT_TRUE(store.value()->LoadTrial(1)->depth);
  // schema 11 rebuilt the candidates row for row, and takes the fate `excluded` and bins
  ASSERT_FALSE(full.candidates.empty());
  EXPECT_EQ(store.value()->LoadTrial(1)->candidates.size(), full.candidates.size());
  EXPECT_EQ(store.value()->LoadTrial(1)->candidates.front().fate, full.candidates.front().fate);
  TrialRecord later = full;
  later.candidates.front().fate = core::CandidateFate::kExcluded;
  later.bin_id = store.value()->AddBin({});
  const int64_t id = store.value()->AddTrial(later);
  EXPECT_EQ(store.value()->LoadTrial(id)->candidates.front().fate, core::CandidateFate::kExcluded);
  EXPECT_EQ(store.value()->BinTrials(*later.bin_id), std::vector<int64_t>{id});
  ASSERT_TRUE(store.value()->StartJob("after", "{}", 2));
  EXPECT_EQ(store.value()->ClaimPile("after", "me", 60).pile, 0);
  EXPECT_TRUE(store.value()->CheckIntegrity());
}

TEST_F(StoreTest, ProcessesOpeningANewStoreAtOnceMigrateItOnce) {
  // a collector creating the store while readers open it: every opener succeeds, and the store
  // ends at the current version with each migration run once
  for (int round = 0; round < 6; ++round) {
    const std::filesystem::path path = dir_ / ("race" + std::to_string(round) + ".db");
    std::vector<pid_t> children;
    for (int w = 0; w < 4; ++w) {
      const pid_t child = ::fork();
      ASSERT_GE(child, 0);
      if (child == 0) {
        // the openers of an existing store retry until the file exists and has a schema
        for (int attempt = 0; attempt < 2000; ++attempt) {
          auto s = Store::Open(path, w == 0 ? Store::Mode::kCreate : Store::Mode::kOpenExisting);
          if (s) ::_exit(s.value()->CheckIntegrity() ? 0 : 5);
          const std::string e = s.error();
          if (e.find("no such store") == std::string::npos &&
              e.find("is empty") == std::string::npos) {
            std::fprintf(stderr, "%s\n", e.c_str());
            ::_exit(4);
          }
          ::usleep(200);
        }
        ::_exit(3);
      }
      children.push_back(child);
    }
    for (pid_t c : children) {
      int status = 0;
      ::waitpid(c, &status, 0);
      ASSERT_TRUE(WIFEXITED(status));
      EXPECT_EQ(WEXITSTATUS(status), 0) << "round " << round;
    }
    auto s = Store::Open(path, Store::Mode::kOpenExisting);
    ASSERT_TRUE(s) << s.error();
  }
}

TEST_F(StoreTest, MigratesFromVersionZero) {
  // version 0 is an empty SQLite file: creating migrates it to the current schema
  sqlite3* db = nullptr;
  sqlite3_open(path_.c_str(), &db);
  sqlite3_close(db);
  auto r = Store::Open(path_, Store::Mode::kCreate);
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r.value()->CheckIntegrity());
  sqlite3_open(path_.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr);
  sqlite3_step(s);
  EXPECT_EQ(sqlite3_column_int(s, 0), kSchemaVersion);
  sqlite3_finalize(s);
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  sqlite3_step(s);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

// A file as binpick wrote it at schema `version` (its migrations up to there and the histogram
// layout), left open for the caller to fill: Exec runs SQL on it and fails the test on an error.
class OldStoreFile {
 public:
  OldStoreFile(const std::string& path, int version) {
    EXPECT_EQ(sqlite3_open(path.c_str(), &db_), SQLITE_OK);
    for (int v = 0; v < version; ++v) Exec(internal::kMigrations[v]);
    Exec(
        "INSERT INTO store_info VALUES ('bins_y', '5'), ('bins_z', '5'), ('bin_width_y', '0.01'), "
        "('bin_width_z', '0.01')");
    Exec("PRAGMA application_id = " + std::to_string(internal::kApplicationId));
    Exec("PRAGMA user_version = " + std::to_string(version));
  }
  void Exec(const std::string& sql) {
    char* err = nullptr;
    EXPECT_EQ(sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK)
        << (err ? err : "");
    sqlite3_free(err);
  }
  void Close() {
    sqlite3_close(db_);
    db_ = nullptr;
  }
  ~OldStoreFile() {
    if (db_) sqlite3_close(db_);
  }

 private:
  sqlite3* db_ = nullptr;
};

// Schema 8 keeps each pose's gates: a pose stored before has none, and says so.
TEST_F(StoreTest, MigratesAVersionSevenStoreToPosesWithTheirGates) {
  OldStoreFile file(path_, 7);
  file.Exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count) VALUES (1, '2026-03-02T10:00:00.000Z', 'simulated', 'unknown', "
      "'unlabelled', 1, 0, 0)");
  file.Exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'unlabelled', 'ingest', '2026-03-02T10:00:00.000Z')");
  file.Exec(
      "INSERT INTO part_poses (trial_id, idx, px, py, pz, qw, qx, qy, qz, error, accepted, "
      "inlier_fraction) VALUES (1, 0, 0, 0, 0.1, 1, 0, 0, 0, 0.009, 0, 0.7)");
  file.Close();
  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(r) << r.error();
  Store& store = *r.value();
  EXPECT_TRUE(store.CheckIntegrity()) << store.CheckIntegrity().error();
  const auto t = store.LoadTrial(1, false);
  ASSERT_EQ(t->poses.size(), 1u);
  EXPECT_FALSE(t->poses[0].accepted);
  EXPECT_EQ(t->poses[0].inlier_fraction, 0.7);
  EXPECT_FALSE(t->poses[0].rejected_by);  // not known: stored before the gates were kept
  EXPECT_FALSE(t->poses[0].violations);
  // a new trial keeps them
  core::Rng rng(8);
  const int64_t id = store.AddTrial(FullTrial(rng));
  EXPECT_EQ(store.LoadTrial(id, false)->poses[1].rejected_by,
            (std::vector<std::string>{"error", "violations", "outside"}));
}

// Schema 9 keeps the description of the cell each trial was made on.
TEST_F(StoreTest, MigratesAVersionEightStoreToTrialsWithTheirCell) {
  OldStoreFile file(path_, 8);
  file.Exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count) VALUES (1, '2026-03-02T10:00:00.000Z', 'real', 'unknown', "
      "'unlabelled', 0, 0, 0)");
  file.Exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'unlabelled', 'ingest', '2026-03-02T10:00:00.000Z')");
  file.Close();
  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(r) << r.error();
  Store& store = *r.value();
  EXPECT_TRUE(store.CheckIntegrity()) << store.CheckIntegrity().error();
  EXPECT_FALSE(store.LoadTrial(1, false)->cell_id);  // made before cells were kept
  core::CellInfo cell;
  cell.name = "hironx@lab";
  cell.part = "l_bracket";
  cell.bin.inner_x = 0.25;
  const int64_t cid = store.AddCell(cell);
  TrialRecord t;
  t.source = TrialSource::kReal;
  t.cell_id = cid;
  const int64_t id = store.AddTrial(t);
  EXPECT_EQ(store.LoadTrial(id, false)->cell_id, cid);
  EXPECT_EQ(store.LoadCell(cid)->bin.inner_x, 0.25);
}

TEST_F(StoreTest, MigratesAVersionOneStoreWithItsTrials) {
  // a store as binpick wrote it at schema 1, with one trial, candidate and contact
  OldStoreFile file(path_, 1);
  auto exec = [&](const std::string& sql) { file.Exec(sql); };
  exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count) VALUES (1, '2026-01-01T00:00:00.000Z', 'simulated', 'success', 'success', "
      "0, 1, 1)");
  exec(
      "INSERT INTO candidates (trial_id, idx, object_idx, grasp_idx, px, py, pz, qw, qx, qy, qz, "
      "preshape, opening, stability, subset, reachable, fate) VALUES (1, 0, 0, 3, 0, 0, 0, 1, 0, "
      "0, 0, 0.06, 0.03, 0.5, 0, 1, 'chosen')");
  exec("INSERT INTO contacts VALUES (1, 0, 1, 0, 'closing', 0.5)");
  exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'success', 'ingest', '2026-01-01T00:00:00.000Z')");
  file.Close();

  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(r) << r.error();
  Store& store = *r.value();
  EXPECT_TRUE(store.CheckIntegrity()) << store.CheckIntegrity().error();
  const auto t = store.LoadTrial(1);
  ASSERT_TRUE(t);
  ASSERT_EQ(t->candidates.size(), 1u);
  EXPECT_EQ(t->candidates[0].grasp, 3);
  EXPECT_EQ(t->candidates[0].fate, core::CandidateFate::kChosen);
  EXPECT_TRUE(t->candidates[0].joints.empty());
  ASSERT_EQ(t->contacts.size(), 1u);
  EXPECT_EQ(t->contacts[0].phase, "closing");
  EXPECT_EQ(t->status, TrialStatus::kExecuted);  // the default for old trials
  EXPECT_FALSE(t->mode);
  EXPECT_TRUE(t->segments.empty());
  // and the migrated store takes the new fields
  core::Rng rng(9);
  const int64_t id = store.AddTrial(FullTrial(rng));
  EXPECT_EQ(store.LoadTrial(id)->segments.size(), 2u);
}

// Schema 5 rebuilds the models table to admit 'gbt': the models' training sets, predictions
// and the trials they chose must come through (a rebuilt parent cascades nothing).
TEST_F(StoreTest, MigratesAVersionFourStoreToBoostedTreesWithNothingLost) {
  OldStoreFile file(path_, 4);
  file.Exec(
      "INSERT INTO models (id, kind, created_at, params_json, training_digest, training_size, "
      "cv_json, bytes) VALUES (3, 'rf', '2026-03-01T00:00:00.000Z', '{}', 'x', 1, '{}', x'00')");
  file.Exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count, mode, model_id) VALUES (1, '2026-03-02T10:00:00.000Z', 'simulated', "
      "'success', 'success', 0, 0, 0, 'discriminator', 3)");
  file.Exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'success', 'ingest', '2026-03-02T10:00:00.000Z')");
  file.Exec(
      "INSERT INTO model_training_set (model_id, trial_id, label_version, label) VALUES "
      "(3, 1, 0, 'success')");
  file.Exec(
      "INSERT INTO predictions (model_id, trial_id, success, score, created_at) VALUES "
      "(3, 1, 1, 0.75, '2026-03-02T10:00:00.000Z')");
  file.Close();
  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(r) << r.error();
  Store& store = *r.value();
  EXPECT_TRUE(store.CheckIntegrity()) << store.CheckIntegrity().error();
  ASSERT_EQ(store.ListModels().size(), 1u);
  EXPECT_EQ(store.TrainingSet(3).size(), 1u);
  EXPECT_EQ(store.LoadTrial(1, false)->model_id, 3);
  const auto predictions = store.Predictions(3);
  ASSERT_EQ(predictions.size(), 1u);
  EXPECT_EQ(predictions.begin()->second.score, 0.75);
  // the migrated store keeps a gbt model, and foreign keys hold again
  ModelRecord gbt;
  gbt.kind = core::ModelKind::kBoostedTrees;
  gbt.params_json = "{}";
  gbt.cv_json = "{}";
  gbt.bytes = {1, 2, 3};
  const int64_t id = store.AddModel(gbt, {{1, 0, Label::kSuccess}});
  EXPECT_EQ(store.LoadModel(id)->kind, core::ModelKind::kBoostedTrees);
  EXPECT_THROW(store.AddModel(gbt, {{99, 0, Label::kSuccess}}), std::exception);  // no trial 99
}

// Schema 6 drops and adds the result and cause columns to widen their CHECKs for 'blocked':
// every trial's result and cause must come through, and the listing's filters still work.
TEST_F(StoreTest, MigratesAVersionFiveStoreToBlockedPicksWithResultsAndCausesKept) {
  OldStoreFile file(path_, 5);
  file.Exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count, result, cause, cause_text) VALUES "
      "(1, '2026-03-02T10:00:00.000Z', 'simulated', 'success', 'success', 0, 0, 0, 'success', "
      "'none', 'success'), "
      "(2, '2026-03-02T10:01:00.000Z', 'simulated', 'failure', 'failure', 0, 0, 0, "
      "'wrong-part', 'other-part', 'part 3 ended in the hand instead of the target')");
  file.Exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'success', 'ingest', '2026-03-02T10:00:00.000Z'), (2, 0, 'failure', 'ingest', "
      "'2026-03-02T10:01:00.000Z')");
  file.Close();
  auto r = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(r) << r.error();
  Store& store = *r.value();
  EXPECT_TRUE(store.CheckIntegrity()) << store.CheckIntegrity().error();
  EXPECT_EQ(store.LoadTrial(1, false)->pick.result, core::PickResult::kSuccess);
  const auto two = store.LoadTrial(2, false);
  EXPECT_EQ(two->pick.result, core::PickResult::kWrongPart);
  EXPECT_EQ(two->pick.cause, core::PickCause::kOtherPart);
  EXPECT_EQ(two->pick.cause_text, "part 3 ended in the hand instead of the target");
  EXPECT_FALSE(two->pick.hand_force);
  EXPECT_FALSE(two->pick.stop_phase);
  TrialFilter f;
  f.cause = core::PickCause::kOtherPart;
  ASSERT_EQ(store.ListTrials(f).size(), 1u);
  EXPECT_EQ(store.ListTrials(f)[0].id, 2);
}

TEST_F(StoreTest, MigratesAVersionTwoStoreToAListingWithTimesAndModels) {
  // a store as binpick wrote it at schema 2: a model and a trial it chose, a training trial
  OldStoreFile file(path_, 2);
  auto exec = [&](const std::string& sql) { file.Exec(sql); };
  exec(
      "INSERT INTO models (id, kind, created_at, params_json, training_digest, training_size, "
      "cv_json, bytes) VALUES (4, 'svm', '2026-03-01T00:00:00.000Z', '{}', 'x', 0, '{}', x'00')");
  exec(
      "INSERT INTO trials (id, created_at, source, outcome, label, pose_count, candidate_count, "
      "contact_count, mode, model_id) VALUES (1, '2026-03-02T10:00:00.000Z', 'simulated', "
      "'success', 'success', 0, 0, 0, 'discriminator', 4), (2, '2026-03-03T11:00:00.000Z', "
      "'simulated', 'failure', 'failure', 0, 0, 0, 'training', NULL)");
  exec(
      "INSERT INTO label_changes (trial_id, version, new_label, changed_by, changed_at) VALUES "
      "(1, 0, 'success', 'ingest', '2026-03-02T10:00:00.000Z'), (2, 0, 'failure', 'ingest', "
      "'2026-03-03T11:00:00.000Z')");
  file.Close();

  {
    auto r = Store::Open(path_, Store::Mode::kOpenExisting);
    ASSERT_TRUE(r) << r.error();
    const auto integrity = r.value()->CheckIntegrity();
    EXPECT_TRUE(integrity) << integrity.error();
    const auto rows = r.value()->ListTrials();
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0].created_at, "2026-03-02T10:00:00.000Z");
    EXPECT_EQ(rows[0].chosen_by, 4);
    EXPECT_EQ(rows[1].created_at, "2026-03-03T11:00:00.000Z");
    EXPECT_FALSE(rows[1].chosen_by);
  }
  // the listing reads the index alone (it covers every column the listing asks for)
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(
      sqlite3_prepare_v2(db,
                         "EXPLAIN QUERY PLAN SELECT id, source, part_id, outcome, label, n IS "
                         "NOT NULL, created_at, model_id FROM trials INDEXED BY trials_listing "
                         "ORDER BY id",
                         -1, &s, nullptr),
      SQLITE_OK);
  std::string plan;
  while (sqlite3_step(s) == SQLITE_ROW)
    plan += reinterpret_cast<const char*>(sqlite3_column_text(s, 3));
  sqlite3_finalize(s);
  EXPECT_NE(plan.find("COVERING INDEX trials_listing"), std::string::npos) << plan;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr);
  sqlite3_step(s);
  EXPECT_EQ(sqlite3_column_int(s, 0), kSchemaVersion);
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST_P(AnyStoreTest, BadSegmentsAndPoseReferencesAreRefused) {
  auto store = Create();
  core::Rng rng(3);
  TrialRecord t = FullTrial(rng);
  t.segments[0].indices = {5, 4};
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  t = FullTrial(rng);
  t.poses[1].segment = 2;  // only 2 segments
  EXPECT_THROW(store->AddTrial(t), std::invalid_argument);
  t = FullTrial(rng);
  t.poses[1].rejected_by = std::vector<std::string>{"error,violations"};  // one column holds them
  try {
    store->AddTrial(t);
    ADD_FAILURE() << "a gate name with a comma was stored";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'error,violations'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(store->TrialCount(), 0);
}

TEST_P(AnyStoreTest, KilledWriterLeavesEveryTrialCompleteOrAbsent) {
  { Create(); }
  core::Rng delays(5);
  for (int round = 0; round < 3; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      // the child writes big trials until it is killed
      auto store = Store::Open(path_, Store::Mode::kOpenExisting);
      if (!store) ::_exit(3);
      core::Rng rng(100 + round);
      for (int i = 0; i < 100000; ++i) {
        TrialRecord t = FullTrial(rng);
        t.depth = SomeDepth(320, 240, rng);
        for (int k = 0; k < 300; ++k) t.candidates.push_back(t.candidates[k % 6]);
        store.value()->AddTrial(t);
      }
      ::_exit(0);
    }
    // wait until the child has committed a trial (a slow build may take a while to start), then
    // kill it at a seeded, arbitrary moment: most likely in the middle of another trial
    {
      auto watcher = Store::Open(path_, Store::Mode::kOpenExisting);
      ASSERT_TRUE(watcher) << watcher.error();
      const int64_t before = watcher.value()->TrialCount();
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
      while (watcher.value()->TrialCount() == before &&
             std::chrono::steady_clock::now() < deadline) {
        ::usleep(2000);
      }
    }
    ::usleep(static_cast<useconds_t>(core::UniformIndex(delays, 60000)));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status)) << "the writer finished before it was killed";
    auto store = Store::Open(path_, Store::Mode::kOpenExisting);
    ASSERT_TRUE(store) << store.error();
    const auto ok = store.value()->CheckIntegrity();
    EXPECT_TRUE(ok) << ok.error();
    EXPECT_GT(store.value()->TrialCount(), 0);
    for (const auto& row : store.value()->ListTrials()) {
      const auto t = store.value()->LoadTrial(row.id);
      ASSERT_TRUE(t);
      EXPECT_TRUE(t->depth) << row.id;
      EXPECT_EQ(t->candidates.size(), 306u) << row.id;
    }
  }
}

TEST_P(AnyStoreTest, ReaderAndWriterInTwoProcesses) {
  { Create(); }
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto store = Store::Open(path_, Store::Mode::kOpenExisting);
    if (!store) ::_exit(3);
    core::Rng rng(9);
    for (int i = 0; i < 150; ++i) store.value()->AddTrial(FullTrial(rng));
    ::_exit(0);
  }
  auto reader = Store::Open(path_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(reader);
  std::size_t last = 0;
  int reads = 0;
  int status = 0;
  while (::waitpid(child, &status, WNOHANG) == 0) {
    const auto rows = reader.value()->ListTrials();
    EXPECT_GE(rows.size(), last);  // never goes backwards, never fails busy
    last = rows.size();
    if (!rows.empty()) {
      EXPECT_TRUE(reader.value()->LoadTrial(rows.back().id));
    }
    ++reads;
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(reader.value()->ListTrials().size(), 150u);
  EXPECT_GT(reads, 3);
}

TEST(Codecs, DepthPngIsLosslessAndBadBytesAreErrors) {
  core::Rng rng(3);
  const core::DepthImage d = SomeDepth(640, 480, rng);
  const auto png = EncodeDepthPng(d);
  const auto back = DecodeDepthPng(png, d.camera);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back.value(), d.depth);
  EXPECT_FALSE(DecodeDepthPng(std::vector<uint8_t>{1, 2, 3}, d.camera));
  core::PinholeCamera small = d.camera;
  small.width = 320;
  EXPECT_NE(DecodeDepthPng(png, small).error().find("640x480"), std::string::npos);
}

TEST(Codecs, IndicesRoundTripAndBadBytesAreErrors) {
  const std::vector<int> idx = {0, 1, 2, 130, 20000, 307199};
  const auto bytes = EncodeIndices(idx);
  EXPECT_EQ(bytes.size(), 1u + 1 + 1 + 2 + 3 + 3);  // varints of 1, 1, 1, 128, 19870, 287199
  const auto back = DecodeIndices(bytes);
  ASSERT_TRUE(back);
  EXPECT_EQ(back.value(), idx);
  EXPECT_TRUE(DecodeIndices(std::vector<uint8_t>{}).value().empty());
  EXPECT_FALSE(DecodeIndices(std::vector<uint8_t>{0x80}));  // truncated
  EXPECT_THROW(EncodeIndices(std::vector<int>{3, 3}), std::invalid_argument);
  EXPECT_THROW(EncodeIndices(std::vector<int>{-1}), std::invalid_argument);
}

TEST(Codecs, CloudCodecIsLossless) {
  core::Rng rng(4);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 5000; ++i) {
    points.emplace_back(core::UniformReal(rng, -1, 1), core::UniformReal(rng, -1, 1),
                        core::UniformReal(rng, 0, 1));
  }
  auto bytes = EncodeCloud(points);
  EXPECT_EQ(DecodeCloud(bytes).value(), points);
  bytes[bytes.size() / 2] ^= 0xFF;
  EXPECT_FALSE(DecodeCloud(bytes));
  EXPECT_FALSE(DecodeCloud(std::vector<uint8_t>{1, 2}));
  EXPECT_TRUE(DecodeCloud(EncodeCloud({})).value().empty());
}

}  // namespace
}  // namespace binpick::storage
