// The commands on a store on PostgreSQL, as a user runs them: collect, relabel with a version
// check, copy to a file and back, and errors that never show a password.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "core/random.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/test_dir.h"
#include "tests/test_postgres.h"

namespace {

using binpick::testing::Binpick;
using binpick::testing::CliRun;
using binpick::testing::TestDatabase;

int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }
// a URL quoted for the shell that runs the command
std::string Q(const std::string& s) { return "'" + s + "'"; }

TEST(PostgresCliTest, CollectRelabelWithAVersionAndCopyToAFileAndBack) {
  binpick::testing::TestDir dir("binpick_pg_cli_");
  TestDatabase db;
  const CliRun init = Binpick("init " + Q(db.url()));
  ASSERT_EQ(init.code, 0) << init.err;
  const CliRun again = Binpick("init " + Q(db.url()));
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("holds a binpick store already"), std::string::npos) << again.err;

  const CliRun collect = Binpick("collect " + Q(db.url()) + " --trials 6 --seed 5");
  ASSERT_EQ(collect.code, 0) << collect.err;
  EXPECT_NE(collect.out.find("6 trials"), std::string::npos) << collect.out;
  const CliRun check = Binpick("check " + Q(db.url()));
  EXPECT_EQ(check.code, 0) << check.err;
  EXPECT_NE(check.out.find("ok (6 trials"), std::string::npos) << check.out;

  // two users relabel trial 1, both having seen version 0: the second is refused
  ASSERT_EQ(Binpick("relabel " + Q(db.url()) + " 1 success --if-version 0 --by ana").code, 0);
  const CliRun late = Binpick("relabel " + Q(db.url()) + " 1 failure --if-version 0 --by ben");
  EXPECT_EQ(late.code, 1);
  EXPECT_EQ(Lines(late.err), 1) << late.err;
  EXPECT_NE(late.err.find("relabelled by ana"), std::string::npos) << late.err;
  EXPECT_NE(late.err.find("now 'success' at version 1"), std::string::npos) << late.err;

  const std::string file = (dir.path() / "copy.db").string();
  const CliRun out = Binpick("copy " + Q(db.url()) + " " + file);
  ASSERT_EQ(out.code, 0) << out.err;
  EXPECT_NE(out.out.find("content digest"), std::string::npos) << out.out;
  EXPECT_NE(out.out.find("trials 6;"), std::string::npos) << out.out;
  const CliRun listed_pg = Binpick("trials --json " + Q(db.url()));
  const CliRun listed_file = Binpick("trials --json " + file);
  ASSERT_EQ(listed_pg.code, 0) << listed_pg.err;
  EXPECT_EQ(nlohmann::json::parse(listed_pg.out), nlohmann::json::parse(listed_file.out));
  EXPECT_EQ(Binpick("history " + file + " 1").out, Binpick("history " + Q(db.url()) + " 1").out);

  // back into the database: it holds trials, so nothing is written
  const CliRun back = Binpick("copy " + file + " " + Q(db.url()));
  EXPECT_EQ(back.code, 1);
  EXPECT_EQ(Lines(back.err), 1) << back.err;
  EXPECT_NE(back.err.find("not empty"), std::string::npos) << back.err;
  EXPECT_EQ(Binpick("trials --json " + Q(db.url())).out, listed_pg.out);
}

TEST(PostgresCliTest, AWrongPasswordOrADownServerIsOneLineThatNeverShowsThePassword) {
  TestDatabase db;
  ASSERT_EQ(Binpick("init " + Q(db.url())).code, 0);
  std::string url = db.url();
  url.replace(0, std::string("postgresql:///").size(), "postgresql://binpick_pw:wrong-secret-7@/");
  url.erase(url.find("&user=binpick"), std::string("&user=binpick").size());
  const CliRun r = Binpick("trials " + Q(url));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("password authentication failed"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("wrong-secret-7"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("binpick_pw:***@"), std::string::npos) << r.err;

  const CliRun down = Binpick(
      "collect " + Q("postgresql://u:hunter2@/x?host=/nonexistent-dir&port=5999") + " --trials 1");
  EXPECT_EQ(down.code, 1);
  EXPECT_EQ(Lines(down.err), 1) << down.err;
  EXPECT_EQ(down.err.find("hunter2"), std::string::npos) << down.err;
  EXPECT_NE(down.err.find("cannot connect"), std::string::npos) << down.err;
}

}  // namespace

namespace {

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// starts binpick with `args` in the background, its output written to `log`; its pid
pid_t Spawn(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(BINPICK_EXE));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(out, 2);
    ::execv(BINPICK_EXE, argv.data());
    ::_exit(127);
  }
  return pid;
}

// each trial's pile, pick and what came of it, in that order (on either back end)
constexpr const char* kPileTrials =
    "SELECT pile_seed || ' ' || pile_pick || ' ' || outcome || ' ' || coalesce(n, -1) || ' ' || "
    "coalesce(result, '-') FROM trials ORDER BY pile_seed, pile_pick";

TEST(PostgresCliTest, FourCollectorsOnOneJobTwoKilledAtRandomDoEveryPileExactlyOnce) {
  binpick::testing::TestDir dir("binpick_pg_job_");
  TestDatabase db;
  ASSERT_EQ(Binpick("init " + Q(db.url())).code, 0);
  constexpr int kPiles = 6;
  const std::vector<std::string> args = {
      "collect", db.url(), "--job",     "farm", "--piles",         std::to_string(kPiles),
      "--seed",  "7",      "--workers", "1",    "--claim-timeout", "2"};
  std::vector<pid_t> collectors;
  auto log = [&](int k) { return dir.path() / ("collector" + std::to_string(k) + ".log"); };
  for (int k = 0; k < 4; ++k) collectors.push_back(Spawn(args, log(k)));
  // once the job is under way, two collectors are killed at seeded, arbitrary moments
  binpick::core::Rng rng(31);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (binpick::testing::PostgresValue(
             db.url(), "SELECT count(*) FROM job_piles WHERE state = 'done'") == "0" &&
         std::chrono::steady_clock::now() < deadline) {
    ::usleep(20000);
  }
  for (int k = 0; k < 2; ++k) {
    ::usleep(static_cast<useconds_t>(binpick::core::UniformIndex(rng, 700000)));
    ::kill(collectors[k], SIGKILL);
  }
  for (int k = 0; k < 4; ++k) {
    int status = 0;
    ::waitpid(collectors[k], &status, 0);
    if (k >= 2) {
      ASSERT_TRUE(WIFEXITED(status));
      EXPECT_EQ(WEXITSTATUS(status), 0) << "collector " << k << ": " << ReadText(log(k));
    }
  }
  EXPECT_EQ(binpick::testing::PostgresValue(db.url(),
                                            "SELECT count(*) FROM job_piles WHERE state = 'done'"),
            std::to_string(kPiles));
  EXPECT_EQ(
      binpick::testing::PostgresValue(
          db.url(), "SELECT (SELECT sum(trials) FROM job_piles) - (SELECT count(*) FROM trials)"),
      "0");
  // the killed collectors held claims (each always holds the pile it is picking): those piles
  // were picked again by the others once the claims lapsed
  EXPECT_GE(std::stoi(binpick::testing::PostgresValue(
                db.url(), "SELECT count(*) FROM job_piles WHERE claims > 1")),
            1);
  const CliRun check = Binpick("check " + Q(db.url()));
  EXPECT_EQ(check.code, 0) << check.err;
  // the same trials as one collector doing the whole job alone
  const std::string ref = (dir.path() / "ref.db").string();
  ASSERT_EQ(Binpick("collect " + ref + " --job farm --piles " + std::to_string(kPiles) +
                    " --seed 7 --workers 2")
                .code,
            0);
  const auto shared = binpick::testing::PostgresRows(db.url(), kPileTrials);
  EXPECT_EQ(shared, binpick::testing::SqliteRows(ref, kPileTrials));
  EXPECT_GE(shared.size(), static_cast<std::size_t>(kPiles));
}

// every file under `dir` and the outputs, searched for `secret`
bool AppearsAnywhere(const std::string& secret, const std::filesystem::path& dir,
                     const std::vector<CliRun>& runs) {
  for (const CliRun& r : runs) {
    if (r.out.find(secret) != std::string::npos || r.err.find(secret) != std::string::npos)
      return true;
  }
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.find(secret) != std::string::npos) return true;
  }
  return false;
}

// the number of trials `binpick trials` lists (its last line: "N trial(s)"), -1 when it failed
int ListedTrials(const std::string& url) {
  const CliRun run = Binpick("trials " + Q(url));
  if (run.code != 0) return -1;
  const size_t end = run.out.rfind(" trial(s)");
  if (end == std::string::npos) return -1;
  const size_t begin = run.out.rfind('\n', end);
  return std::stoi(run.out.substr(begin == std::string::npos ? 0 : begin + 1, end));
}

TEST(PostgresCliTest, TheListTheReportAndTheGuiReadAndRelabelWhileACollectorWrites) {
  binpick::testing::TestDir dir("binpick_pg_readers_");
  TestDatabase db;
  ASSERT_EQ(Binpick("init " + Q(db.url())).code, 0);
  constexpr int kTrials = 12;
  const pid_t writer = Spawn({"collect", db.url(), "--trials", std::to_string(kTrials), "--seed",
                              "12", "--workers", "1", "--fresh-pile"},
                             dir.path() / "collect.log");
  // a failed assertion returns early: the writer is stopped then, before its database is dropped
  bool reaped = false;
  struct StopUnlessReaped {
    pid_t pid;
    const bool& reaped;
    ~StopUnlessReaped() {
      if (reaped) return;
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  } stop{writer, reaped};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  while (ListedTrials(db.url()) == 0 && std::chrono::steady_clock::now() < deadline) {
    ::usleep(50000);
  }
  // rounds of readers while the writer runs: each lists, reports and relabels trial 1 in the GUI
  int rounds = 0, rounds_mid_write = 0, last = 0;
  int status = 0;
  bool writing = true;
  while (writing) {
    const int before = ListedTrials(db.url());
    ASSERT_GE(before, last) << "round " << rounds;  // a listing never loses trials
    const std::string k = std::to_string(rounds);
    const std::filesystem::path script = dir.path() / ("relabel" + k + ".txt");
    std::ofstream(script) << "select 1\nlabel " << (rounds % 2 == 0 ? "success" : "failure")
                          << " read while a collector writes\norder newest\n";
    const CliRun report =
        Binpick("report " + Q(db.url()) + " --out " + (dir.path() / ("report" + k)).string() +
                " --gallery 2 --size 240x180 --no-replays");
    EXPECT_EQ(report.code, 0) << report.err;
    const CliRun gui =
        Binpick("gui " + Q(db.url()) + " --headless --script " + script.string() + " --snapshot " +
                (dir.path() / ("gui" + k + ".png")).string() + " --size 640x400 --by reader");
    EXPECT_EQ(gui.code, 0) << gui.err;
    ++rounds;
    writing = ::waitpid(writer, &status, WNOHANG) == 0;
    reaped = !writing;
    if (writing && before > 0 && before < kTrials) ++rounds_mid_write;
    last = before;
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << ReadText(dir.path() / "collect.log");
  EXPECT_GE(rounds_mid_write, 1) << "the readers did not overlap the writer";
  std::cout << rounds << " rounds of readers, " << rounds_mid_write << " while the writer wrote\n";
  EXPECT_EQ(ListedTrials(db.url()), kTrials);
  // every relabel of the readers is in trial 1's history, none lost to the writer
  EXPECT_EQ(
      binpick::testing::PostgresValue(db.url(),
                                      "SELECT count(*) FROM label_changes WHERE trial_id = 1 AND "
                                      "changed_by = 'reader'"),
      std::to_string(rounds));
  const CliRun check = Binpick("check " + Q(db.url()));
  EXPECT_EQ(check.code, 0) << check.err << check.out;
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "report0" / "index.html"));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "gui0.png"));
}

TEST(PostgresCliTest, APasswordInTheUrlAppearsInNoOutputReportOrError) {
  binpick::testing::TestDir dir("binpick_pg_secret_");
  TestDatabase db;
  // a store owned by the role that must give its password (scripts/pg-cluster.sh)
  ASSERT_EQ(binpick::testing::PostgresExec(binpick::testing::PostgresAdminUrl(),
                                           "ALTER DATABASE " + db.name() + " OWNER TO binpick_pw"),
            "");
  ASSERT_EQ(binpick::testing::PostgresExec(db.url(), "ALTER SCHEMA public OWNER TO binpick_pw"),
            "");
  std::string url = db.url();
  url.replace(0, std::string("postgresql:///").size(),
              "postgresql://binpick_pw:binpick-test-secret@/");
  url.erase(url.find("&user=binpick"), std::string("&user=binpick").size());
  std::vector<CliRun> runs;
  runs.push_back(Binpick("collect " + Q(url) + " --trials 4 --seed 3 --workers 1"));
  ASSERT_EQ(runs.back().code, 0) << runs.back().err;
  runs.push_back(Binpick("train " + Q(url) + " --kind rf --cv 0"));
  runs.push_back(Binpick("models " + Q(url)));
  runs.push_back(Binpick("check " + Q(url)));
  runs.push_back(Binpick("trials " + Q(url)));
  runs.push_back(Binpick("failures " + Q(url)));
  runs.push_back(Binpick("report " + Q(url) + " --out " + (dir.path() / "report").string() +
                         " --gallery 2 --size 240x180 --no-replays"));
  EXPECT_EQ(runs.back().code, 0) << runs.back().err;
  runs.push_back(Binpick("show " + Q(url) + " 99"));  // an error naming the store
  EXPECT_EQ(runs.back().code, 1);
  runs.push_back(Binpick("copy " + Q(url) + " " + Q(url)));
  EXPECT_EQ(runs.back().code, 1);
  EXPECT_FALSE(AppearsAnywhere("binpick-test-secret", dir.path(), runs));
  EXPECT_NE(runs.back().err.find("binpick_pw:***@"), std::string::npos) << runs.back().err;
}

TEST(PostgresCliTest, AServerRestartedMidCollectIsOneLineAndLeavesEveryTrialWhole) {
  // a cluster of this test's own, restarted while a collect writes into it
  binpick::testing::TestDir dir("binpick_pg_restart_");
  // (a Unix socket's path has at most 107 characters: a short folder of its own)
  const std::string cluster = "/tmp/bp-restart-" + std::to_string(::getpid());
  const std::string script = std::string(BINPICK_SOURCE_DIR) + "/scripts/pg-cluster.sh";
  ASSERT_EQ(std::system(("bash " + script + " start " + cluster + " > /dev/null").c_str()), 0);
  const std::string url = "postgresql:///postgres?host=" + cluster + "&port=5432&user=binpick";
  ASSERT_EQ(Binpick("init " + Q(url)).code, 0);
  const std::filesystem::path err = dir.path() / "collect.err";
  const pid_t collect = ::fork();
  if (collect == 0) {
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::execl(BINPICK_EXE, BINPICK_EXE, "collect", url.c_str(), "--trials", "500", "--seed", "4",
            "--workers", "1", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // once trials arrive, the server restarts under the writer
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  auto trials = [&] {
    const std::string v = binpick::testing::PostgresValue(url, "SELECT count(*) FROM trials");
    return v.empty() ? 0 : std::stoi(v);
  };
  while (trials() < 3 && std::chrono::steady_clock::now() < deadline) {
    ::usleep(50000);
  }
  const std::string bindir = "$(pg_config --bindir)";
  const std::string as_server = ::getuid() == 0 ? "runuser -u nobody -- " : "";
  ASSERT_EQ(std::system((as_server + bindir + "/pg_ctl -D " + cluster +
                         "/data -m fast -w restart " + "-l " + cluster + "/server.log > /dev/null")
                            .c_str()),
            0);
  int status = 0;
  ::waitpid(collect, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(err);
  const std::string message((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(Lines(message), 1) << message;
  EXPECT_NE(message.find("binpick: error: "), std::string::npos) << message;
  // every trial the store holds is whole
  const CliRun check = Binpick("check " + Q(url));
  EXPECT_EQ(check.code, 0) << check.err << check.out;
  EXPECT_NE(check.out.find("ok ("), std::string::npos) << check.out;
  std::system(("bash " + script + " stop " + cluster).c_str());
}

}  // namespace
