// The simulated cell's commands, run as a user would.
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/file_io.h"
#include "storage/cloud_io.h"
#include "storage/codecs.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/app/cli/shared_fixture.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class SimCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  binpick::testing::TestDir test_dir_{"binpick_simcli_"};
  const fs::path& dir_ = test_dir_.path();
};

TEST_F(SimCliTest, CommittedAssetsAreWhatTheGeneratorMakes) {
  const CliRun r = Binpick("make-assets --out " + P("parts"));
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path committed = fs::path(BINPICK_ASSETS_DIR) / "parts";
  for (const char* f :
       {"l_bracket.json", "l_bracket.stl", "flanged_shaft.json", "flanged_shaft.stl"}) {
    EXPECT_EQ(Slurp(dir_ / "parts" / f), Slurp(committed / f)) << f;
  }
  // and the grasp databases are the planner's with the default seed and the part's default size
  for (const auto& [part, size] : {std::pair{"l_bracket", 1000}, std::pair{"flanged_shaft", 170}}) {
    const std::string out = P(std::string(part) + ".grasps.json");
    const CliRun g = Binpick(std::string("plan-grasps ") + part + " --out " + out);
    ASSERT_EQ(g.code, 0) << g.err;
    EXPECT_NE(g.out.find("planned " + std::to_string(size) + " grasps"), std::string::npos)
        << g.out;
    EXPECT_EQ(Slurp(out), Slurp(committed / (std::string(part) + ".grasps.json"))) << part;
  }
  // --count overrides the part's default
  const CliRun small = Binpick("plan-grasps l_bracket --count 40 --out " + P("small.json"));
  ASSERT_EQ(small.code, 0) << small.err;
  EXPECT_NE(small.out.find("planned 40 grasps"), std::string::npos) << small.out;
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir_ / "small.json"))["grasps"].size(), 40u);
  // a part that is not built in: its file says how many grasps its database holds
  nlohmann::json custom = nlohmann::json::parse(Slurp(dir_ / "parts" / "l_bracket.json"));
  custom["grasp_count"] = 60;
  { std::ofstream(dir_ / "parts" / "custom.json") << custom.dump(2); }
  const CliRun own = Binpick("plan-grasps " + P("parts/custom.json") + " --out " + P("c.json"));
  ASSERT_EQ(own.code, 0) << own.err;
  EXPECT_NE(own.out.find("planned 60 grasps"), std::string::npos) << own.out;
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir_ / "c.json"))["grasps"].size(), 60u);
}

TEST_F(SimCliTest, SimSceneWritesConsistentFilesDeterministically) {
  const CliRun r = Binpick("sim-scene --seed 4 --out " + P("a"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f :
       {"depth.png", "preview.png", "cloud.pcd", "poses.json", "scene.xml", "l_bracket.stl"}) {
    EXPECT_TRUE(fs::exists(dir_ / "a" / f)) << f;
  }
  const nlohmann::json poses = nlohmann::json::parse(Slurp(dir_ / "a" / "poses.json"));
  EXPECT_EQ(poses["format"], "binpick-sim-scene");
  ASSERT_EQ(poses["parts"].size(), 9u);
  int in_bin = 0, seen = 0;
  for (const auto& p : poses["parts"]) {
    in_bin += p["in_bin"].get<bool>();
    seen += p["visible_pixels"].get<int>() > 0;
  }
  EXPECT_EQ(in_bin, 9);
  EXPECT_GE(seen, 5);  // a pile hides some parts, never most
  // the cloud is the depth image back-projected: one point per pixel with a return
  const auto png = binpick::core::ReadBinaryFile(dir_ / "a" / "depth.png");
  ASSERT_TRUE(png.ok());
  const auto depth = binpick::storage::DecodeDepthPng(png.value(), binpick::core::PinholeCamera{});
  ASSERT_TRUE(depth.ok()) << depth.error();
  const auto cloud = binpick::storage::ReadCloud(dir_ / "a" / "cloud.pcd");
  ASSERT_TRUE(cloud.ok()) << cloud.error();
  const auto returns =
      std::count_if(depth.value().begin(), depth.value().end(), [](uint16_t v) { return v > 0; });
  EXPECT_EQ(static_cast<long>(cloud.value().size()), returns);
  EXPECT_GT(returns, 200000);
  // the same seed in another process: the same bytes
  ASSERT_EQ(Binpick("sim-scene --seed 4 --out " + P("b")).code, 0);
  EXPECT_EQ(Slurp(dir_ / "a" / "depth.png"), Slurp(dir_ / "b" / "depth.png"));
  EXPECT_EQ(Slurp(dir_ / "a" / "poses.json"), Slurp(dir_ / "b" / "poses.json"));
  EXPECT_EQ(Slurp(dir_ / "a" / "scene.xml"), Slurp(dir_ / "b" / "scene.xml"));
  ASSERT_EQ(Binpick("sim-scene --seed 5 --out " + P("c")).code, 0);
  EXPECT_NE(Slurp(dir_ / "a" / "poses.json"), Slurp(dir_ / "c" / "poses.json"));
}

TEST_F(SimCliTest, SimGraspReportsTheSameOutcomeEveryRun) {
  auto run = [] {
    const CliRun r = Binpick("sim-grasp --seed 1 --part 3 --grasp 0 --json");
    EXPECT_EQ(r.code, 0) << r.err;
    nlohmann::json j = nlohmann::json::parse(r.out);
    j.erase("wall_time");
    return j;
  };
  const nlohmann::json a = run(), b = run();
  EXPECT_EQ(a, b);
  EXPECT_TRUE(a.contains("success"));
  const std::string result = a["result"];
  EXPECT_EQ(a["success"].get<bool>(), result == "success");
  for (const auto& c : a["contacts"]) {
    EXPECT_NE(c["part"].get<int>(), 3);  // contacts are with neighbours only
    const std::string phase = c["phase"];
    EXPECT_TRUE(phase == "approach" || phase == "closing" || phase == "lift" || phase == "transfer")
        << phase;
  }
  const CliRun text = Binpick("sim-grasp --seed 1 --part 3 --grasp 0");
  EXPECT_EQ(text.code, 0);
  EXPECT_NE(text.out.find("outcome: "), std::string::npos) << text.out;
}

TEST_F(SimCliTest, DemoWritesSimulatedTrialsAndTrainsBothModels) {
  // demo --trials 14 --test-trials 3 --cv 3, made once for this and the render tests
  const fs::path demo = binpick::testing::DemoFixture();
  ASSERT_FALSE(demo.empty());
  CliRun r;
  r.out = binpick::testing::FixtureOutput(demo);
  // it says what is simulated and that the live pipeline chose the grasps
  EXPECT_NE(r.out.find("simulated MuJoCo cell"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("through the live pipeline"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[svm] model 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[rf] model 2"), std::string::npos) << r.out;
  // each model's held-out picks against training mode, with intervals and the z-test
  size_t summaries = 0;
  for (size_t at = r.out.find("picking success if stopping on predicted failure: ");
       at != std::string::npos;
       at = r.out.find("picking success if stopping on predicted failure: ", at + 1)) {
    const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
    EXPECT_NE(line.find(" in training mode: "), std::string::npos) << line;
    EXPECT_NE(line.find(" points, p = "), std::string::npos) << line;
    EXPECT_NE(line.find("] of 14 in training mode"), std::string::npos) << line;
    ++summaries;
  }
  EXPECT_EQ(summaries, 2u) << r.out;
  for (const char* store_name : {"demo/store.db", "demo/held-out.db"}) {
    const std::string store = (demo / store_name).string();
    const CliRun check = Binpick("check " + store);
    EXPECT_EQ(check.code, 0) << check.out << check.err;
    const CliRun trials = Binpick("trials " + store + " --json");
    ASSERT_EQ(trials.code, 0) << trials.err;
    const nlohmann::json list = nlohmann::json::parse(trials.out);
    // every trial is recorded, those that found nothing to pick too; 14 (or 3) were picks
    int executed = 0;
    for (const auto& t : list) {
      EXPECT_EQ(t["source"], "simulated");
      if (t["outcome"] == "success" || t["outcome"] == "failure") {
        ++executed;
        EXPECT_EQ(t["label"], t["outcome"]);  // the label is the physics' outcome, as ingested
      } else {
        EXPECT_EQ(t["label"], "unlabelled") << t.dump();
      }
    }
    EXPECT_EQ(executed, std::string(store_name) == "demo/store.db" ? 14 : 3) << store_name;
    EXPECT_GE(static_cast<int>(list.size()), executed);
  }
  // an executed trial: its estimated poses, and the 1,000 grasps of the bracket's database on
  // each accepted one
  const std::string store = (demo / "demo/store.db").string();
  const CliRun executed = Binpick("trials " + store + " --json --outcome success");
  ASSERT_EQ(executed.code, 0) << executed.err;
  const nlohmann::json first = nlohmann::json::parse(executed.out).at(0);
  const CliRun show = Binpick("show " + store + " " + std::to_string(first["id"].get<int>()));
  EXPECT_EQ(show.code, 0);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      show.out, m, std::regex(R"((\d+) part pose\(s\) \((\d+) accepted\), (\d+) candidate)")))
      << show.out;
  EXPECT_GE(std::stoi(m[2]), 1);
  EXPECT_LE(std::stoi(m[2]), std::stoi(m[1]));
  EXPECT_EQ(std::stoi(m[3]), 1000 * std::stoi(m[2]));
  EXPECT_NE(show.out.find("frame perception"), std::string::npos) << show.out;  // the default
}

TEST_F(SimCliTest, BadArgumentsAreNamed) {
  const CliRun g = Binpick("sim-grasp --seed 1 --part 0 --grasp 9999");
  EXPECT_EQ(g.code, 1);
  EXPECT_NE(g.err.find("--grasp 9999 is not in 0..999"), std::string::npos) << g.err;
  const CliRun p = Binpick("sim-grasp --seed 1 --part 9 --grasp 0");
  EXPECT_EQ(p.code, 1);
  EXPECT_NE(p.err.find("--part 9"), std::string::npos) << p.err;
  const CliRun t = Binpick("sim-scene --part-type teapot --out " + P("t"));
  EXPECT_EQ(t.code, 1);
  EXPECT_NE(t.err.find("teapot"), std::string::npos) << t.err;
  EXPECT_EQ(Binpick("sim-scene --seed 1").code, 2);  // --out missing
  // the demo reads its part before it writes anything
  const CliRun d = Binpick("demo --part-type teapot --out " + P("d"));
  EXPECT_EQ(d.code, 1);
  EXPECT_NE(d.err.find("teapot"), std::string::npos) << d.err;
  EXPECT_FALSE(std::filesystem::exists(P("d")));
  EXPECT_EQ(Binpick("demo --perception lidar --out " + P("d")).code, 2);
}

TEST_F(SimCliTest, DemoWithoutHeldOutPicksWritesNoHeldOutStore) {
  const CliRun r = Binpick("demo --out " + P("n") + " --trials 2 --test-trials 0 --cv 0");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(P("n/store.db")));
  EXPECT_FALSE(std::filesystem::exists(P("n/held-out.db")));
  EXPECT_EQ(r.out.find("held-out.db"), std::string::npos) << r.out;
}

}  // namespace
