// The store commands as a user runs them: exit codes, outputs, and a store left unchanged by
// bad input.
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/test_dir.h"

namespace {

using binpick::testing::Binpick;
using binpick::testing::CliRun;

int OneLine(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

class StoreCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = P("s.db");
    ASSERT_EQ(Binpick("init " + store_).code, 0);
  }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  int TrialCount() {
    const CliRun r = Binpick("trials --json " + store_);
    EXPECT_EQ(r.code, 0) << r.err;
    return static_cast<int>(nlohmann::json::parse(r.out).size());
  }
  // a scene from `synth` and a meta file for it, with the given outcome
  std::string SceneMeta(const std::string& outcome) {
    if (!std::filesystem::exists(P("scene/cloud.pcd"))) {
      EXPECT_EQ(
          Binpick("synth --trials 1 --seed 4 --out " + P("d.csv") + " --scene-dir " + P("scene"))
              .code,
          0);
    }
    std::ifstream grasps(P("scene/grasps.json"));
    const auto g = nlohmann::json::parse(grasps)["grasps"][0];
    std::ifstream pose_file(P("scene/target_pose.txt"));
    std::string pose;
    pose_file >> pose;
    std::vector<double> v;
    std::stringstream ss(pose);
    for (std::string x; std::getline(ss, x, ',');) v.push_back(std::stod(x));
    nlohmann::json meta = {{"outcome", outcome},
                           {"grasp", g},
                           {"target",
                            {{"mesh", "scene/target.stl"},
                             {"position", {v[0], v[1], v[2]}},
                             {"quaternion", {v[3], v[4], v[5], v[6]}},
                             {"error", 0.002}}}};
    const std::string path = P("meta_" + outcome + ".json");
    std::ofstream(path) << meta.dump();
    return path;
  }
  binpick::testing::TestDir test_dir_{"binpick_store_cli_"};
  const std::filesystem::path& dir_ = test_dir_.path();
  std::string store_;
};

TEST_F(StoreCliTest, ImportListShowExport) {
  const CliRun im = Binpick("import " + store_ + " --cloud " + P("scene_missing.pcd"));
  EXPECT_EQ(im.code, 1);
  const std::string meta = SceneMeta("failure");
  const CliRun ok =
      Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd") + " --meta " + meta);
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("as trial 1: outcome failure, label failure"), std::string::npos) << ok.out;
  ASSERT_EQ(Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd")).code, 0);
  EXPECT_EQ(TrialCount(), 2);

  const CliRun show = Binpick("show --json " + store_ + " 1");
  ASSERT_EQ(show.code, 0) << show.err;
  const auto j = nlohmann::json::parse(show.out);
  EXPECT_EQ(j["outcome"], "failure");
  EXPECT_EQ(j["source"], "imported");
  EXPECT_GT(j["features"]["n"].get<int>(), 0);
  EXPECT_GT(j["features"]["removed_as_target"].get<int>(), 0);  // the target's own points
  EXPECT_EQ(j["poses"].size(), 1u);

  const CliRun filtered = Binpick("trials --json --label unlabelled " + store_);
  ASSERT_EQ(filtered.code, 0);
  const auto rows = nlohmann::json::parse(filtered.out);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["id"], 2);

  ASSERT_EQ(Binpick("export " + store_ + " --trial 1 --cloud " + P("back.pcd")).code, 0);
  // the exported cloud imports again as the same cloud
  ASSERT_EQ(Binpick("import " + store_ + " --cloud " + P("back.pcd")).code, 0);
  const auto a = nlohmann::json::parse(Binpick("features --json --cloud " + P("scene/cloud.pcd") +
                                               " --grasps " + P("scene/grasps.json"))
                                           .out);
  const auto b = nlohmann::json::parse(
      Binpick("features --json --cloud " + P("back.pcd") + " --grasps " + P("scene/grasps.json"))
          .out);
  EXPECT_EQ(a["points"], b["points"]);
  EXPECT_EQ(a["grasps"][0]["n"], b["grasps"][0]["n"]);
  ASSERT_EQ(Binpick("export " + store_ + " --features " + P("f.csv")).code, 0);
  std::ifstream csv(P("f.csv"));
  std::string header, comment, row;
  std::getline(csv, comment);
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(header.rfind("trial,n,sum_h", 0), 0u);
  EXPECT_EQ(row.rfind("1,", 0), 0u);
}

TEST_F(StoreCliTest, BadInputLeavesTheStoreUnchanged) {
  ASSERT_EQ(Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd") + " --meta " +
                    SceneMeta("success"))
                .code,
            0);
  auto count_lines = [&] { return Binpick("history " + store_ + " 1").out; };
  const std::string history_before = count_lines();
  // a cloud with NaNs, a garbage cloud, a bad label, unknown ids
  {
    std::ofstream out(P("nan.pcd"));
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
           "2\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 0\nnan nan nan\n";
  }
  std::ofstream(P("garbage.pcd")) << "garbage garbage\n";
  const std::vector<std::string> bad = {
      "import " + store_ + " --cloud " + P("nan.pcd"),
      "import " + store_ + " --cloud " + P("garbage.pcd"),
      "relabel " + store_ + " 1 maybe",
      "relabel " + store_ + " 99 success",
      "undo " + store_ + " 99",
      "show " + store_ + " 99",
      "export " + store_ + " --trial 99 --cloud " + P("x.pcd"),
      "evaluate " + store_ + " --model 42",
      "trials " + store_ + " --label maybe",
  };
  for (const std::string& args : bad) {
    const CliRun r = Binpick(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.err;
    EXPECT_EQ(OneLine(r.err), 1) << args << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("binpick: error: ", 0), 0u) << r.err;
  }
  EXPECT_NE(Binpick(bad[0]).err.find("non-finite"), std::string::npos);
  EXPECT_EQ(TrialCount(), 1);
  EXPECT_EQ(count_lines(), history_before);
}

TEST_F(StoreCliTest, NotAStoreAndNewerStoresAreClearErrors) {
  std::ofstream(P("text.db")) << "not sqlite";
  const CliRun r = Binpick("trials " + P("text.db"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a SQLite database"), std::string::npos);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(store_.c_str(), &db), SQLITE_OK);
  const std::string newer_version =
      "PRAGMA user_version = " + std::to_string(binpick::storage::kSchemaVersion + 1);
  sqlite3_exec(db, newer_version.c_str(), nullptr, nullptr, nullptr);
  sqlite3_close(db);
  const CliRun newer = Binpick("trials " + store_);
  EXPECT_EQ(newer.code, 1);
  EXPECT_NE(newer.err.find("newer than this binpick"), std::string::npos) << newer.err;
  EXPECT_EQ(Binpick("init " + store_).code, 1);  // init never overwrites
}

TEST_F(StoreCliTest, CheckReportsAHealthyStoreAndAnIncompleteTrial) {
  ASSERT_EQ(Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd") + " --meta " +
                    SceneMeta("success"))
                .code,
            0);
  const CliRun ok = Binpick("check " + store_);
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("ok (1 trials"), std::string::npos) << ok.out;
  // a trial row that claims a pose it does not have, as a damaged file would
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(store_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(db, "UPDATE trials SET pose_count = 5 WHERE id = 1", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(db);
  const CliRun bad = Binpick("check " + store_);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("trial 1 is incomplete"), std::string::npos) << bad.err;
}

TEST_F(StoreCliTest, RelabelUndoRedoHistory) {
  ASSERT_EQ(Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd") + " --meta " +
                    SceneMeta("success"))
                .code,
            0);
  ASSERT_EQ(Binpick("relabel " + store_ + " 1 failure --reason \"finger slipped\" --by alice").code,
            0);
  ASSERT_EQ(Binpick("relabel " + store_ + " 1 unlabelled --by bob").code, 0);
  ASSERT_EQ(Binpick("undo " + store_ + " 1").code, 0);
  ASSERT_EQ(Binpick("redo " + store_ + " 1").code, 0);
  ASSERT_EQ(Binpick("undo " + store_ + " 1").code, 0);
  ASSERT_EQ(Binpick("undo " + store_ + " 1").code, 0);
  EXPECT_EQ(Binpick("undo " + store_ + " 1").code, 1);  // back at the ingest label
  const auto h = nlohmann::json::parse(Binpick("history --json " + store_ + " 1").out);
  ASSERT_EQ(h.size(), 7u);
  EXPECT_EQ(h[1]["by"], "alice");
  EXPECT_EQ(h[1]["reason"], "finger slipped");
  EXPECT_EQ(h[6]["new"], "success");
  const auto t = nlohmann::json::parse(Binpick("show --json " + store_ + " 1").out);
  EXPECT_EQ(t["label"], "success");
  EXPECT_EQ(t["outcome"], "success");  // the cell's report never moves
  EXPECT_EQ(t["label_version"], 6);
}

TEST_F(StoreCliTest, TrainModelsEvaluateAndPredictedFilter) {
  // twelve trials, half failures
  for (int i = 0; i < 12; ++i) {
    const CliRun r = Binpick("import " + store_ + " --cloud " + P("scene/cloud.pcd") + " --meta " +
                             SceneMeta(i % 2 ? "success" : "failure"));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  for (const char* kind : {"svm", "rf"}) {
    const CliRun t =
        Binpick(std::string("train ") + store_ + " --kind " + kind + " --trees 20 --cv 3");
    ASSERT_EQ(t.code, 0) << t.err;
    EXPECT_NE(t.out.find("on 12 labelled trials (6 success, 6 failure)"), std::string::npos)
        << t.out;
  }
  const auto models = nlohmann::json::parse(Binpick("models --json " + store_).out);
  ASSERT_EQ(models.size(), 2u);
  EXPECT_EQ(models[0]["training_size"], 12);
  EXPECT_EQ(models[0]["training_digest"], models[1]["training_digest"]);
  EXPECT_EQ(models[1]["params"]["trees"], 20);
  const CliRun e = Binpick("evaluate --json " + store_ + " --model 2");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(nlohmann::json::parse(e.out)["samples"], 12);
  const auto yes =
      nlohmann::json::parse(Binpick("trials --json --predicted success --model 1 " + store_).out);
  const auto no =
      nlohmann::json::parse(Binpick("trials --json --predicted failure --model 1 " + store_).out);
  EXPECT_EQ(yes.size() + no.size(), 12u);
  // a relabel changes the next model's training-set digest
  ASSERT_EQ(Binpick("relabel " + store_ + " 3 success").code, 0);
  ASSERT_EQ(Binpick("train " + store_ + " --kind svm").code, 0);
  const auto after = nlohmann::json::parse(Binpick("models --json " + store_).out);
  EXPECT_NE(after[2]["training_digest"], after[0]["training_digest"]);
  // a single class cannot train: exit 1, nothing stored
  for (int id = 1; id <= 12; ++id)
    ASSERT_EQ(Binpick("relabel " + store_ + " " + std::to_string(id) + " success").code, 0);
  const CliRun single = Binpick("train " + store_ + " --kind rf");
  EXPECT_EQ(single.code, 1);
  EXPECT_NE(single.err.find("single class"), std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(Binpick("models --json " + store_).out).size(), 3u);
}

// `v` and `w` equal, numbers to 1e-9 relative, without the keys that differ between two runs
// of the same seed (when the trial was written and labelled, how long its stages took, where its
// store is)
void ExpectSameAnswers(const nlohmann::json& v, const nlohmann::json& w, const std::string& at) {
  static const std::set<std::string> kRunKeys = {"created_at", "changed_at", "times",
                                                 "timings",    "store",      "path"};
  if (v.is_number() && w.is_number()) {
    const double a = v.get<double>();
    const double b = w.get<double>();
    EXPECT_LE(std::abs(a - b), 1e-9 * std::max(1.0, std::abs(a))) << at << ": " << a << " " << b;
    return;
  }
  ASSERT_EQ(v.type(), w.type()) << at;
  if (v.is_object()) {
    ASSERT_EQ(v.size(), w.size()) << at;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (kRunKeys.count(it.key()) != 0) continue;
      ASSERT_TRUE(w.contains(it.key())) << at << "." << it.key();
      ExpectSameAnswers(it.value(), w[it.key()], at + "." + it.key());
    }
  } else if (v.is_array()) {
    ASSERT_EQ(v.size(), w.size()) << at;
    for (std::size_t i = 0; i < v.size(); ++i)
      ExpectSameAnswers(v[i], w[i], at + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_EQ(v, w) << at;
  }
}

TEST(CandidatePackCliTest, AStoreOfPacksAnswersAsOneOfRowsDoes) {
  binpick::testing::TestDir dir("binpick_packs_");
  const std::string packed = (dir.path() / "packed.db").string();
  const std::string rows = (dir.path() / "rows.db").string();
  const std::string collect = " --trials 4 --seed 3 --workers 1";
  ASSERT_EQ(Binpick("collect " + packed + collect).code, 0);
  ::setenv("BINPICK_STORE_CANDIDATE_ROWS", "1", 1);
  const CliRun made = Binpick("collect " + rows + collect);
  ::unsetenv("BINPICK_STORE_CANDIDATE_ROWS");
  ASSERT_EQ(made.code, 0) << made.err;
  // the same trials: thousands of candidates each, all but a few dozen in one pack
  const auto value = [](const std::string& store, const std::string& sql) {
    sqlite3* db = nullptr;
    sqlite3_open_v2(store.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr);
    const int64_t v = sqlite3_step(s) == SQLITE_ROW ? sqlite3_column_int64(s, 0) : -1;
    sqlite3_finalize(s);
    sqlite3_close(db);
    return v;
  };
  const int64_t candidates = value(packed, "SELECT sum(candidate_count) FROM trials");
  EXPECT_EQ(value(rows, "SELECT sum(candidate_count) FROM trials"), candidates);
  EXPECT_GT(candidates, 4000);
  EXPECT_EQ(value(rows, "SELECT count(*) FROM candidate_packs"), 0);
  EXPECT_EQ(value(rows, "SELECT count(*) FROM candidates"), candidates);
  EXPECT_GT(value(packed, "SELECT sum(packed) FROM candidate_packs"), candidates * 9 / 10);
  const std::string copied = (dir.path() / "copy.db").string();
  ASSERT_EQ(Binpick("copy " + packed + " " + copied).code, 0);
  for (const std::string& store : {packed, rows, copied})
    EXPECT_EQ(Binpick("check " + store).code, 0) << store;
  const auto json = [](const std::string& args) {
    const CliRun r = Binpick(args);
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    return nlohmann::json::parse(r.out);
  };
  for (int id = 1; id <= 4; ++id) {
    const std::string show = "show --json ";
    const nlohmann::json want = json(show + rows + " " + std::to_string(id));
    ExpectSameAnswers(json(show + packed + " " + std::to_string(id)), want,
                      "trial " + std::to_string(id));
    ExpectSameAnswers(json(show + copied + " " + std::to_string(id)), want,
                      "copied trial " + std::to_string(id));
  }
  for (const std::string cmd : {"failures --json ", "nothing-to-pick --json "})
    ExpectSameAnswers(json(cmd + packed), json(cmd + rows), cmd);
  // and candidate by candidate, as the GUI's list and the trial pictures read them
  using binpick::storage::Store;
  auto a = Store::Open(packed, Store::Mode::kOpenExisting);
  auto b = Store::Open(rows, Store::Mode::kOpenExisting);
  ASSERT_TRUE(a && b);
  for (int64_t id = 1; id <= 4; ++id) {
    const auto p = a.value()->LoadTrial(id, false);
    const auto r = b.value()->LoadTrial(id, false);
    ASSERT_TRUE(p && r);
    ASSERT_EQ(p->candidates.size(), r->candidates.size());
    for (std::size_t i = 0; i < p->candidates.size(); ++i) {
      const auto& x = p->candidates[i];
      const auto& y = r->candidates[i];
      ASSERT_EQ(x.fate, y.fate) << id << "/" << i;
      ASSERT_EQ(x.subset, y.subset) << id << "/" << i;
      ASSERT_EQ(x.stability, y.stability) << id << "/" << i;
      ASSERT_EQ(x.grasp, y.grasp) << id << "/" << i;
      ASSERT_EQ(x.grasp_W.grasp_opening, y.grasp_W.grasp_opening) << id << "/" << i;
      ASSERT_LE((x.grasp_W.X_WG.matrix() - y.grasp_W.X_WG.matrix()).cwiseAbs().maxCoeff(), 1e-12)
          << id << "/" << i;
    }
  }
}

}  // namespace
