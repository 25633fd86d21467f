// snapshot and report, run as CI runs them: no X server, DISPLAY unset.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "render/image.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/app/cli/shared_fixture.h"

namespace {

namespace fs = std::filesystem;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

class RenderCliTest : public ::testing::Test {
 protected:
  // one small demo store (simulated trials, an SVM and a random forest) read by every test here,
  // made once per build (tests/app/cli/shared_fixture.h); what the tests write goes to dir_
  // (the demo is made in SetUp: a failure in SetUpTestSuite would make googletest skip the
  // tests, and ctest count them as skipped, not failed)
  static void SetUpTestSuite() {
    ::unsetenv("DISPLAY");
    ::unsetenv("WAYLAND_DISPLAY");
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("binpick_rendercli_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete demo_;
    demo_ = nullptr;
  }
  void SetUp() override {
    if (demo_ == nullptr) demo_ = new fs::path(binpick::testing::DemoFixture());
    ASSERT_FALSE(demo_->empty()) << "the demo store could not be made";
  }
  static std::string Store() { return (*demo_ / "demo" / "store.db").string(); }
  static std::string P(const std::string& name) { return (*dir_ / name).string(); }
  static fs::path* dir_;
  static fs::path* demo_;
};
fs::path* RenderCliTest::dir_ = nullptr;
fs::path* RenderCliTest::demo_ = nullptr;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int DistinctColours(const binpick::render::Image& im) {
  std::set<uint32_t> colours;
  for (size_t i = 0; i < im.rgba.size(); i += 4)
    colours.insert(uint32_t{im.rgba[i]} << 16 | uint32_t{im.rgba[i + 1]} << 8 | im.rgba[i + 2]);
  return static_cast<int>(colours.size());
}

TEST_F(RenderCliTest, SnapshotWritesThePictureOfATrialWithNoDisplay) {
  ASSERT_EQ(std::getenv("DISPLAY"), nullptr);
  const CliRun r =
      Binpick("snapshot " + Store() + " 1 --out " + P("g.png") + " --view grasp --size 320x240");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + P("g.png") + " (320x240, trial 1, grasp view)"),
            std::string::npos)
      << r.out;
  const auto g = binpick::render::ReadPng(P("g.png"));
  ASSERT_TRUE(g) << g.error();
  EXPECT_EQ(g.value().width, 320);
  EXPECT_EQ(g.value().height, 240);
  EXPECT_GT(DistinctColours(g.value()), 200);  // a picture, not a cleared buffer
  ASSERT_EQ(Binpick("snapshot " + Store() + " 1 --out " + P("t.png") +
                    " --view top --size 320x240 --color-by segment --candidates")
                .code,
            0);
  const auto t = binpick::render::ReadPng(P("t.png"));
  ASSERT_TRUE(t);
  EXPECT_NE(t.value().rgba, g.value().rgba);
  // the same command twice gives the same pixels
  ASSERT_EQ(
      Binpick("snapshot " + Store() + " 1 --out " + P("g2.png") + " --view grasp --size 320x240")
          .code,
      0);
  EXPECT_EQ(binpick::render::ReadPng(P("g2.png")).value().rgba, g.value().rgba);
}

TEST_F(RenderCliTest, SnapshotRejectsBadInputWithAClearMessage) {
  CliRun r = Binpick("snapshot " + Store() + " 999 --out " + P("x.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no trial 999"), std::string::npos) << r.err;
  r = Binpick("snapshot " + Store() + " 1 --out " + P("x.png") + " --size 10x10");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--size"), std::string::npos) << r.err;
  r = Binpick("snapshot " + Store() + " 1 --out " + P("x.png") + " --size big");
  EXPECT_NE(r.err.find("WxH"), std::string::npos) << r.err;
  r = Binpick("snapshot " + Store() + " 1 --out " + P("x.png") + " --view side");
  EXPECT_NE(r.err.find("--view must be top, front or grasp, got side"), std::string::npos) << r.err;
  r = Binpick("snapshot " + Store() + " 1 --out " + P("x.jpg"));
  EXPECT_NE(r.err.find(".png"), std::string::npos) << r.err;
  r = Binpick("snapshot " + P("missing.db") + " 1 --out " + P("x.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(fs::exists(P("x.png")));
  EXPECT_EQ(Binpick("snapshot " + Store()).code, 2);  // CLI11: the trial and --out are required
}

TEST_F(RenderCliTest, ReportIsAFolderABrowserReadsWithEveryImageItNames) {
  const CliRun r =
      Binpick("report " + Store() + " --out " + P("rep") + " --gallery 6 --size 240x180");
  ASSERT_EQ(r.code, 0) << r.err;
  // every trial of the store (12 picks, and the trials that found nothing to pick)
  const CliRun listed = Binpick("trials " + Store() + " --json");
  ASSERT_EQ(listed.code, 0) << listed.err;
  const size_t trials = nlohmann::json::parse(listed.out).size();
  EXPECT_GE(trials, 12u);
  EXPECT_NE(r.out.find(std::to_string(trials) + " trial(s), 6 in the gallery"), std::string::npos)
      << r.out;
  const std::string html = Slurp(P("rep") + "/index.html");
  ASSERT_FALSE(html.empty());
  // every referenced file exists, and nothing points outside the folder or to the network
  const std::regex ref(R"((src|href)=\"([^\"]+)\")");
  int images = 0, links = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator();
       ++it) {
    const std::string target = (*it)[2];
    EXPECT_EQ(target.find("://"), std::string::npos) << target;
    EXPECT_NE(target.front(), '/') << target;
    if (target.front() == '#') {
      // a link within the page (the failure table to the gallery): its card is there
      EXPECT_NE(html.find("id=\"" + target.substr(1) + "\""), std::string::npos) << target;
      ++links;
      continue;
    }
    EXPECT_TRUE(fs::exists(P("rep") + "/" + target)) << target;
    images += (*it)[1] == "src";
  }
  EXPECT_GT(links, 0) << "the failure table links no trial to the gallery";
  EXPECT_NE(html.find("Why picks failed"), std::string::npos);
  EXPECT_NE(html.find("img/failures_by_cause.png"), std::string::npos);
  EXPECT_GE(images, 6 * 2 + 2);  // per trial a pile and a histogram at least, plus the charts
  // both models with their digests and confusion matrices; the SVM's plane
  EXPECT_NE(html.find("Model 1: svm"), std::string::npos);
  EXPECT_NE(html.find("Model 2: rf"), std::string::npos);
  EXPECT_NE(html.find("img/model_1_plane.png"), std::string::npos);
  EXPECT_NE(html.find("training-set digest"), std::string::npos);
  // the gallery leads with the newest model's errors, then the other failed picks, then the
  // rest by category: the rank never goes back
  const std::regex card(R"(<h3>trial \d+: ([a-z ]+))");
  const std::vector<std::string> rank = {"false positive", "false negative", "true positive",
                                         "true negative", "unlabelled or without features"};
  int last = 0, cards = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), card); it != std::sregex_iterator();
       ++it) {
    const std::string name = (*it)[1];
    int k = 0;
    while (k < 5 && name.rfind(rank[static_cast<size_t>(k)], 0) != 0) ++k;
    ASSERT_LT(k, 5) << name;
    // the card's own table says whether the pick failed
    const size_t at = static_cast<size_t>(it->position());
    const size_t end = html.find("</div>\n", html.find("</table>", at));
    const bool failed =
        html.substr(at, end - at).find("<td>outcome</td><td>failure</td>") != std::string::npos;
    const int at_rank = k < 2 ? k : failed ? 2 : k + 1;
    EXPECT_GE(at_rank, last) << name;
    last = at_rank;
    ++cards;
  }
  EXPECT_EQ(cards, 6);
}

TEST_F(RenderCliTest, ReportFiltersAndRejectsAnUnknownModel) {
  ASSERT_EQ(Binpick("report " + Store() + " --out " + P("s") + " --label success --gallery 0").code,
            0);
  const std::string html = Slurp(P("s") + "/index.html");
  // the store's counts hold only successes, and so does the failure section
  const size_t from = html.find("<h2>Store</h2>"), to = html.find("<h2>", from + 1);
  ASSERT_NE(from, std::string::npos);
  const std::string counts = html.substr(from, to - from);
  EXPECT_EQ(counts.find("<td>failure</td>"), std::string::npos);
  EXPECT_NE(counts.find("<td>success</td>"), std::string::npos);
  // the failure section counts what happened to those picks: labels of success whose pick
  // failed by the simulator's judgement are the sensor's errors
  {
    auto store =
        binpick::storage::Store::Open(Store(), binpick::storage::Store::Mode::kOpenExisting);
    ASSERT_TRUE(store) << store.error();
    binpick::storage::TrialFilter f;
    f.label = binpick::storage::Label::kSuccess;
    f.with_predictions = false;
    const auto truth = store.value()->TrueOutcomes();
    int executed = 0, failed = 0;
    for (const auto& r : store.value()->ListTrials(f)) {
      ++executed;
      failed += truth.at(r.id) == binpick::storage::Outcome::kFailure;
    }
    EXPECT_NE(html.find(std::to_string(executed) + " executed pick(s), " + std::to_string(failed) +
                        " failure(s)"),
              std::string::npos);
  }
  // the review queue of the whole store, as binpick suspects ranks it (its 4 labelled
  // successes allow 4 folds)
  const CliRun queue = Binpick("suspects " + Store() + " --top 1 --json --folds 4");
  ASSERT_EQ(queue.code, 0) << queue.err;
  const auto first = nlohmann::json::parse(queue.out)["suspects"][0];
  EXPECT_NE(html.find("<h2 id=\"review\">Labels to review</h2>"), std::string::npos);
  EXPECT_NE(html.find("<tr><td>1</td><td>" + std::to_string(first["trial"].get<int64_t>())),
            std::string::npos);
  const CliRun bad = Binpick("report " + Store() + " --out " + P("b") + " --model 99");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("no model 99"), std::string::npos) << bad.err;
  EXPECT_EQ(Binpick("report " + Store() + " --out " + P("b") + " --label maybe").code, 1);
}

}  // namespace
