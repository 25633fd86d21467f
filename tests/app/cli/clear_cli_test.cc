// binpick clear and binpick bins, run as a user would: a bin picked until it ends with its
// figures, and bad input refused in one line with the store unchanged.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::storage::Store;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

class ClearCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  std::unique_ptr<Store> Make(const std::string& name) {
    auto s = Store::Open(P(name), Store::Mode::kCreate);
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return std::move(s).value();
  }
  std::unique_ptr<Store> Open(const std::string& name) {
    auto s = Store::Open(P(name), Store::Mode::kOpenExisting);
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return std::move(s).value();
  }
  static void ExpectOneLine(const CliRun& r, const std::string& names) {
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  binpick::testing::TestDir test_dir_{"binpick_clearcli_"};
  const fs::path& dir_ = test_dir_.path();
};

TEST_F(ClearCliTest, ABinIsPickedUntilItEndsAndListedWithItsFigures) {
  const CliRun r =
      Binpick("clear " + P("c.db") + " --bins 1 --seed 35 --perception cloud --workers 1");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* line : {"1 bins ended", "parts cleared: ", "success per pick: ",
                           "bins that need a person: ", "successful picks an hour (MPPH)"}) {
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  }
  const CliRun listed = Binpick("bins " + P("c.db"));
  ASSERT_EQ(listed.code, 0) << listed.err;
  EXPECT_NE(listed.out.find("cell s"), std::string::npos) << listed.out;
  const CliRun json = Binpick("bins " + P("c.db") + " --json");
  ASSERT_EQ(json.code, 0) << json.err;
  const nlohmann::json j = nlohmann::json::parse(json.out);
  ASSERT_EQ(j["bins"].size(), 1u);
  const nlohmann::json& bin = j["bins"][0];
  EXPECT_EQ(bin["parts"], 9);
  EXPECT_FALSE(bin["end"].is_null());
  EXPECT_NE(bin["end"], "interrupted");
  EXPECT_EQ(j["figures"]["bins"], 1);
  EXPECT_GT(bin["cell_seconds"].get<double>(), 0.0);
  // the bin's figures are its trials'
  const auto store = Open("c.db");
  const auto ids = store->BinTrials(bin["id"].get<int64_t>());
  ASSERT_EQ(static_cast<int>(ids.size()), bin["trials"].get<int>());
  int picks = 0, successes = 0;
  double cycle = 0;
  for (const int64_t id : ids) {
    const auto t = store->LoadTrial(id);
    ASSERT_TRUE(t);
    picks += t->status == binpick::storage::TrialStatus::kExecuted;
    successes += t->true_outcome == binpick::storage::Outcome::kSuccess;
    for (const auto& [stage, s] : t->timings) cycle += stage == "cycle" ? s : 0;
  }
  EXPECT_EQ(bin["picks"], picks);
  EXPECT_EQ(bin["successes"], successes);
  EXPECT_NEAR(bin["cell_seconds"].get<double>(), cycle, 1e-9);
  EXPECT_EQ(j["figures"]["cleared"], successes);
}

TEST_F(ClearCliTest, BadInputIsOneLineAndExitOneWithTheStoreUnchanged) {
  ExpectOneLine(Binpick("clear " + P("new.db") + " --bins 0"), "--bins 0");
  EXPECT_FALSE(fs::exists(P("new.db")));
  ExpectOneLine(Binpick("clear " + P("new.db") + " --bins 1 --part-type no_such_part"),
                "no_such_part");
  EXPECT_FALSE(fs::exists(P("new.db")));
  { auto store = Make("empty.db"); }
  const std::string before = Open("empty.db")->ContentDigest();
  ExpectOneLine(Binpick("clear " + P("empty.db") + " --bins 1 --model 9"), "no model with id 9");
  // a store of another part type
  {
    auto store = Make("shaft.db");
    binpick::storage::TrialRecord t;
    t.part_id = store->AddPart("flanged_shaft", "stl", std::vector<uint8_t>{1, 2, 3});
    t.cloud = {Eigen::Vector3f(0, 0, 0)};
    store->AddTrial(t);
  }
  const std::string shaft_before = Open("shaft.db")->ContentDigest();
  ExpectOneLine(Binpick("clear " + P("shaft.db") + " --bins 1"),
                "holds trials of flanged_shaft, not of --part-type l_bracket");
  EXPECT_EQ(Open("empty.db")->ContentDigest(), before);
  EXPECT_EQ(Open("shaft.db")->ContentDigest(), shaft_before);
  const CliRun none = Binpick("bins " + P("empty.db"));
  EXPECT_EQ(none.code, 0);
  EXPECT_NE(none.out.find("no bins in"), std::string::npos) << none.out;
  ExpectOneLine(Binpick("bins " + P("missing.db")), "missing.db");
}

}  // namespace
