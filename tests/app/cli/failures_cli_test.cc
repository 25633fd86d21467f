// Why picks failed, from the command line: each executed pick's result and first cause in
// `show`, `trials` and `failures`; `replay` reproducing stored picks in a new process; the
// refusals of replay and repeatability; a meta file's result at import.
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "render/image.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/app/cli/shared_fixture.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::storage::Store;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

nlohmann::json Json(const std::string& args) {
  const CliRun r = Binpick(args);
  EXPECT_EQ(r.code, 0) << args << ": " << r.err;
  return nlohmann::json::parse(r.out);
}

// one store read by every test (brackets and shafts, piles picked until empty, cloud and frame
// perception), collected once per build (tests/app/cli/shared_fixture.h); what the tests write goes
// to dir_
class FailuresCliTest : public ::testing::Test {
 protected:
  // (the store is made in SetUp: a failure in SetUpTestSuite would make googletest skip the
  // tests, and ctest count them as skipped, not failed)
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("binpick_failures_cli_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete store_;
    store_ = nullptr;
  }
  void SetUp() override {
    if (store_ == nullptr) {
      const fs::path shared = binpick::testing::FailureStoreFixture();
      store_ = new std::string(shared.empty() ? "" : (shared / "s.db").string());
    }
    ASSERT_FALSE(store_->empty()) << "the shared store could not be made";
  }
  static fs::path* dir_;
  static std::string* store_;
};
fs::path* FailuresCliTest::dir_ = nullptr;
std::string* FailuresCliTest::store_ = nullptr;

void CheckFilters(const std::string* store_) {
  const nlohmann::json all = Json("trials --json " + *store_);
  const nlohmann::json successes = Json("trials --json --result success " + *store_);
  int expected = 0;
  for (const auto& t : all) expected += t["result"] == "success";
  EXPECT_EQ(static_cast<int>(successes.size()), expected);
  for (const auto& t : successes) EXPECT_EQ(t["cause"], "none");
  const CliRun bad = Binpick("trials --result pushed " + *store_);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("--result must be"), std::string::npos) << bad.err;
  const CliRun bad_cause = Binpick("trials --cause nope " + *store_);
  EXPECT_EQ(bad_cause.code, 1);
  EXPECT_NE(bad_cause.err.find("pose-off"), std::string::npos) << bad_cause.err;
}

void CheckRefusals(const std::string* store_, const fs::path* dir_) {
  const auto size = fs::file_size(*store_);
  CliRun r = Binpick("replay " + *store_ + " 9999");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no trial 9999"), std::string::npos) << r.err;
  const nlohmann::json trials = Json("trials --json " + *store_);
  for (const auto& t : trials) {
    if (!t["result"].is_null()) continue;
    r = Binpick("replay " + *store_ + " " + std::to_string(t["id"].get<int>()));
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("was not executed"), std::string::npos) << r.err;
    break;
  }
  // a trial recorded on a cell that differs now: its digest no longer matches
  const fs::path changed = *dir_ / "changed.db";
  fs::copy_file(*store_, changed, fs::copy_options::overwrite_existing);
  {
    auto s = Store::Open(changed, Store::Mode::kOpenExisting);
    ASSERT_TRUE(s);
  }
  ASSERT_EQ(std::system(("sqlite3 " + changed.string() +
                         " \"UPDATE trials SET cell_digest = 'feed' || substr(cell_digest, 5)\"")
                            .c_str()),
            0);
  r = Binpick("replay " + changed.string() + " 1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("recorded on another cell"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // … which --on-current-cell replays on the cell as it is now (here the same physics under
  // another digest, so the pick comes out as stored), saying that the cell differs
  r = Binpick("replay --json --on-current-cell " + changed.string() + " 1");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json current = nlohmann::json::parse(r.out);
  EXPECT_TRUE(current["cell_changed"].get<bool>());
  EXPECT_TRUE(current["reproduced"].get<bool>()) << current.dump();
  r = Binpick("replay --on-current-cell " + changed.string() + " 1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("on the current cell, which differs from the trial's"), std::string::npos)
      << r.out;
  // a store written before schema 4
  const fs::path old = *dir_ / "old.db";
  fs::copy_file(fs::path(BINPICK_TEST_DATA_DIR) / "store-v3.db", old,
                fs::copy_options::overwrite_existing);
  r = Binpick("replay " + old.string() + " 1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("older than schema 4"), std::string::npos) << r.err;
  r = Binpick("repeatability " + old.string() + " --pose-noise 0.5,0.5");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no simulated pick that can be replayed"), std::string::npos) << r.err;
  r = Binpick("repeatability " + *store_ + " --pose-noise 0.5");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--pose-noise must be MM,DEG"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(*store_), size);
}

TEST_F(FailuresCliTest, EveryExecutedPickHasAResultAndAFirstCauseAndTheBreakdownCountsThem) {
  const nlohmann::json trials = Json("trials --json " + *store_);
  int executed = 0, failures = 0, first_executed = 0;
  for (const auto& t : trials) {
    if (t["result"].is_null()) {
      EXPECT_EQ(t["outcome"], "unknown");  // not executed
      continue;
    }
    ++executed;
    EXPECT_EQ(t["result"] == "success", t["outcome"] == "success") << t.dump();
    EXPECT_EQ(t["cause"] == "none", t["outcome"] == "success") << t.dump();
    EXPECT_NE(t["cause"], "unknown") << "a simulated pick always has a cause: " << t.dump();
    failures += t["outcome"] == "failure";
    const nlohmann::json shown =
        Json("show --json " + *store_ + " " + std::to_string(t["id"].get<int>()));
    EXPECT_EQ(shown["pick"]["result"], t["result"]);
    EXPECT_FALSE(shown["pick"]["cause_text"].get<std::string>().empty());
    EXPECT_EQ(shown["pick"]["cell_digest"].get<std::string>().size(), 64u);
    for (const auto& c : shown["contacts"]) EXPECT_TRUE(c["peak_force"].is_number()) << c.dump();
    // what the arm felt: always measured in simulation; a stop exactly when blocked
    EXPECT_GE(shown["pick"]["hand_force"].get<double>(), 0) << shown["pick"].dump();
    EXPECT_GE(shown["pick"]["approach_shortfall"].get<double>(), 0) << shown["pick"].dump();
    EXPECT_EQ(shown["pick"]["stop_phase"].is_string(), t["result"] == "blocked")
        << shown["pick"].dump();
    if (first_executed == 0) first_executed = t["id"].get<int>();
  }
  const CliRun shown = Binpick("show " + *store_ + " " + std::to_string(first_executed));
  EXPECT_NE(shown.out.find("the arm: the hand met at most "), std::string::npos) << shown.out;
  ASSERT_GT(executed, 5);
  const nlohmann::json b = Json("failures --json " + *store_);
  EXPECT_EQ(b["executed"], executed);
  EXPECT_EQ(b["failures"], failures);
  int in_cells = 0, failed_in_cells = 0;
  for (const auto& c : b["cells"]) {
    in_cells += c["count"].get<int>();
    EXPECT_EQ(c["count"].get<size_t>(), c["trials"].size());
    if (c["result"] != "success") failed_in_cells += c["count"].get<int>();
    EXPECT_TRUE(c["pose"] == "right" || c["pose"] == "off") << c.dump();  // simulated: truth known
  }
  EXPECT_EQ(in_cells, executed);
  EXPECT_EQ(failed_in_cells, failures);
  int by_cause = 0;
  for (const auto& [cause, n] : b["failures_by_cause"].items()) by_cause += n.get<int>();
  EXPECT_EQ(by_cause, failures);
  // the text form says the same
  const CliRun text = Binpick("failures " + *store_);
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find(std::to_string(executed) + " executed pick(s), " +
                          std::to_string(failures) + " failure(s)"),
            std::string::npos)
      << text.out;
  CheckFilters(store_);
}

TEST_F(FailuresCliTest, ReplayReproducesStoredPicksOfBothPartsAndBothPerceptions) {
  // the first executed pick of each run (SetUpTestSuite's trials 1-8, 9-12 and 13-15), the
  // first later pick of a pile, and the first pick of each result kind
  const nlohmann::json trials = Json("trials --json " + *store_);
  int replayed = 0, later_picks = 0, failures = 0;
  std::set<int> runs;
  std::set<std::string> kinds;
  for (const auto& t : trials) {
    if (t["result"].is_null()) continue;
    const int id = t["id"].get<int>();
    const int run = id <= 8 ? 0 : id <= 12 ? 1 : 2;
    const bool later = later_picks == 0 &&
                       Json("show --json " + *store_ + " " + std::to_string(id))["pile_pick"] > 0;
    const bool first_of_run = runs.insert(run).second;
    const bool first_of_kind = kinds.insert(t["result"].get<std::string>()).second;
    if (!first_of_run && !first_of_kind && !later) continue;
    const nlohmann::json r = Json("replay --json " + *store_ + " " + std::to_string(id));
    EXPECT_TRUE(r["reproduced"].get<bool>()) << r.dump();
    EXPECT_EQ(r["result"], t["result"]);
    ++replayed;
    later_picks += !r["earlier_picks"].empty();
    failures += t["result"] != "success";
  }
  EXPECT_GE(replayed, 4);  // a pick of each run and a later pick of a pile at least
  EXPECT_GT(later_picks, 0) << "no pick after the first of a pile was replayed";
  EXPECT_GT(failures, 0);
  // the first failure that ran its whole motion (not blocked), drawn frame by frame with no
  // display: a frame every 40 ms of the pick, and the strip of its key moments
  for (const auto& t : trials) {
    if (t["result"].is_null() || t["result"] == "success" || t["result"] == "blocked") continue;
    const fs::path frames = *dir_ / "frames";
    const nlohmann::json r =
        Json("replay --json " + *store_ + " " + std::to_string(t["id"].get<int>()) + " --frames " +
             frames.string() + " --size 320x240");
    EXPECT_TRUE(r["reproduced"].get<bool>());
    const int n = r["frames"].get<int>();
    EXPECT_GT(n, 40);  // a pick lasts about 2.5 s
    int pngs = 0;
    for (const auto& e : fs::directory_iterator(frames)) pngs += e.path().extension() == ".png";
    EXPECT_EQ(pngs, n + 1);  // and strip.png
    const auto strip = binpick::render::ReadPng(frames / "strip.png");
    ASSERT_TRUE(strip) << strip.error();
    EXPECT_EQ(strip.value().height, 240 * 3 / 5);
    EXPECT_GE(strip.value().width, 3 * 320 * 3 / 5);  // at least three moments side by side
    break;
  }
  CheckRefusals(store_, dir_);
}

// Each trial that found nothing to pick has its pile rebuilt to its capture (the earlier picks
// of the pile executed again): the rebuilt frame is the stored one, pixel for pixel, and the
// parts it shows at least half are counted.
TEST_F(FailuresCliTest, NothingToPickRebuildsEachSuchPileAndCountsThePartsItShows) {
  auto opened = Store::Open(*store_, Store::Mode::kOpenExisting);
  ASSERT_TRUE(opened) << opened.error();
  const std::vector<int64_t> ids =
      opened.value()->TrialsWithStatus(binpick::storage::TrialStatus::kNothingToPick);
  const int64_t trials = opened.value()->TrialCount();
  ASSERT_FALSE(ids.empty()) << "the shared store has no trial that found nothing to pick";
  for (const int64_t id : ids) {
    EXPECT_EQ(opened.value()->LoadTrial(id, false)->status,
              binpick::storage::TrialStatus::kNothingToPick);
  }
  const nlohmann::json j = Json("nothing-to-pick --json " + *store_);
  EXPECT_EQ(j["trials"], trials);
  EXPECT_EQ(j["nothing_to_pick"], ids.size());
  EXPECT_EQ(j["rebuilt_equal_to_stored"], ids.size());
  ASSERT_EQ(j["list"].size(), ids.size());
  int seen = 0, later = 0;
  for (size_t k = 0; k < ids.size(); ++k) {
    const nlohmann::json& x = j["list"][k];
    EXPECT_EQ(x["trial"], ids[k]);
    EXPECT_TRUE(x["same_capture"].get<bool>()) << x.dump();
    EXPECT_GE(x["visible_parts"].get<int>(), 0);
    EXPECT_LE(x["visible_parts"].get<int>(), 9);
    seen += x["visible_parts"].get<int>() >= 3;
    const std::string stage = x["stage"];
    EXPECT_EQ(stage, x["part_sized_segments"] == 0 ? "no part-sized segment"
                     : x["accepted"] == 0          ? "no pose accepted"
                                                   : "no grasp reachable and clear of the box");
    later += Json("show --json " + *store_ + " " + std::to_string(ids[k]))["pile_pick"] > 0;
  }
  EXPECT_GT(later, 0) << "no trial after the first of a pile was rebuilt";
  EXPECT_EQ(j["nothing_to_pick_while_visible"], seen);
  // every part counts at a visible fraction of 0; none when 10 must be
  const nlohmann::json all =
      Json("nothing-to-pick --json --min-visible 0 --min-parts 1 " + *store_);
  for (const auto& x : all["list"]) EXPECT_EQ(x["visible_parts"], 9) << x.dump();
  EXPECT_EQ(
      Json("nothing-to-pick --json --min-parts 10 " + *store_)["nothing_to_pick_while_visible"], 0);
  // the text form says the same, with the interval
  const CliRun text = Binpick("nothing-to-pick " + *store_);
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find(std::to_string(trials) + " trials, " + std::to_string(ids.size()) +
                          " found nothing to pick ("),
            std::string::npos)
      << text.out;
  EXPECT_NE(text.out.find("with at least 3 parts at least 50.0 % visible in the capture: " +
                          std::to_string(seen) + " ("),
            std::string::npos)
      << text.out;
  // bad input: one line, exit 2
  const CliRun bad = Binpick("nothing-to-pick " + *store_ + " --min-visible 1.5");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--min-visible"), std::string::npos) << bad.err;
}

// Trials recorded with the arm unlimited (as stores made before the arm had limits) replay on
// the unlimited arm, not on today's default.
TEST(FailuresCli, ReplayRecognisesTrialsOfTheUnlimitedArm) {
  const binpick::testing::TestDir dir("binpick_");
  const std::string store = (dir.path() / "u.db").string();
  CliRun r = Binpick("collect " + store +
                     " --trials 3 --seed 11 --fresh-pile --arm-force-limit 0 --collision-stop 0");
  ASSERT_EQ(r.code, 0) << r.err;
  int replayed = 0;
  for (const auto& t : Json("trials --json " + store)) {
    if (t["result"].is_null()) continue;
    const nlohmann::json back =
        Json("replay --json " + store + " " + std::to_string(t["id"].get<int>()));
    EXPECT_TRUE(back["reproduced"].get<bool>()) << back.dump();
    EXPECT_EQ(back["result"], t["result"]);
    ++replayed;
  }
  EXPECT_GT(replayed, 0);
}

TEST_F(FailuresCliTest, RepeatabilityGivesEachPicksSuccessFractionAndTheCeiling) {
  const nlohmann::json j =
      Json("repeatability --json " + *store_ + " --trials 2 --repeats 2 --seed 4 --workers 2");
  ASSERT_EQ(j["picks"].size(), 2u);
  double mean = 0, ceiling = 0;
  for (const auto& p : j["picks"]) {
    const double v = p["p"].get<double>();
    EXPECT_TRUE(v == 0 || v == 0.5 || v == 1) << v;  // two repeats
    mean += v / 2;
    ceiling += std::max(v, 1 - v) / 2;
  }
  EXPECT_NEAR(j["mean_p"].get<double>(), mean, 1e-12);
  EXPECT_NEAR(j["ceiling"].get<double>(), ceiling, 1e-12);
  EXPECT_GT(j["pose_noise"]["mm"].get<double>(), 0);  // the store's median right-pose error
  // the same seed gives the same fractions, on one worker as on two
  const nlohmann::json again =
      Json("repeatability --json " + *store_ + " --trials 2 --repeats 2 --seed 4 --workers 1");
  EXPECT_EQ(again["picks"], j["picks"]);
}

TEST(FailuresCli, AnImportedTrialCarriesItsMetaFilesResultAndCause) {
  const binpick::testing::TestDir test_dir("binpick_failures_import_");
  const fs::path& dir = test_dir.path();
  const std::string store = (dir / "i.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  ASSERT_EQ(Binpick("synth --trials 1 --seed 4 --out " + (dir / "d.csv").string() +
                    " --scene-dir " + (dir / "scene").string())
                .code,
            0);
  const std::string cloud = (dir / "scene" / "cloud.pcd").string();
  auto write_meta = [&](const nlohmann::json& meta) {
    const std::string path = (dir / "meta.json").string();
    std::ofstream(path) << meta.dump();
    return path;
  };
  std::string meta = write_meta({{"outcome", "failure"},
                                 {"result", "missed"},
                                 {"contacts",
                                  {{{"finger", -1},
                                    {"part_index", 0},
                                    {"phase", "closing"},
                                    {"time", 0.6},
                                    {"peak_force", 9.0}}}}});
  CliRun r = Binpick("import " + store + " --cloud " + cloud + " --meta " + meta);
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json shown = Json("show --json " + store + " 1");
  EXPECT_EQ(shown["pick"]["result"], "missed");
  EXPECT_EQ(shown["pick"]["cause"], "neighbour-on-closing");
  EXPECT_EQ(shown["pick"]["cause_text"],
            "finger -y closed on part 0 (9.0 N) and the target was not held");
  // without a result, nothing is made up
  meta = write_meta({{"outcome", "failure"}});
  ASSERT_EQ(Binpick("import " + store + " --cloud " + cloud + " --meta " + meta).code, 0);
  shown = Json("show --json " + store + " 2");
  EXPECT_EQ(shown["pick"]["result"], "unknown");
  EXPECT_EQ(shown["pick"]["cause"], "unknown");
  // a result that contradicts the outcome, or no result at all: refused, nothing written
  meta = write_meta({{"outcome", "failure"}, {"result", "success"}});
  r = Binpick("import " + store + " --cloud " + cloud + " --meta " + meta);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("contradicts the outcome"), std::string::npos) << r.err;
  meta = write_meta({{"outcome", "failure"}, {"result", "exploded"}});
  r = Binpick("import " + store + " --cloud " + cloud + " --meta " + meta);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(Json("trials --json " + store).size(), 2u);
  r = Binpick("replay " + store + " 1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("is imported, not simulated"), std::string::npos) << r.err;
}

}  // namespace
