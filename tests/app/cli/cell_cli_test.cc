// The cell protocol end to end, as a user runs it: `binpick cell serve` in one process, collect
// and pick with --cell in another, and the faults a network brings.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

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

// A child process running `binpick ARGS`; its first stdout line is kept (the server's
// "serving … on HOST:PORT"). Killed with SIGTERM when it goes out of scope.
class Child {
 public:
  explicit Child(const std::vector<std::string>& args, const char* program = BINPICK_EXE) {
    int out[2];
    EXPECT_EQ(::pipe(out), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      std::vector<char*> argv{const_cast<char*>(program)};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(program, argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    out_ = ::fdopen(out[0], "r");
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      Wait();
    }
    if (out_) std::fclose(out_);
  }
  std::string Line() {
    char buf[512] = "";
    if (std::fgets(buf, sizeof buf, out_) == nullptr) return "";
    return buf;
  }
  void Kill() { ::kill(pid_, SIGKILL); }
  int Wait() {
    int status = 0;
    if (pid_ > 0 && ::waitpid(pid_, &status, 0) == pid_) pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
};

// A cell server in a child process that prints "… on 127.0.0.1:PORT" first: `binpick cell serve
// ARGS` on a free loopback port, or with `program`, that program and ARGS as given (the Python
// template). url() is where it listens.
class Server {
 public:
  explicit Server(std::vector<std::string> extra = {}, const char* program = nullptr) {
    std::vector<std::string> args;
    if (program == nullptr) args = {"cell", "serve", "--listen", "127.0.0.1:0"};
    args.insert(args.end(), extra.begin(), extra.end());
    child_ = std::make_unique<Child>(args, program ? program : BINPICK_EXE);
    line_ = child_->Line();
    const size_t at = line_.find("127.0.0.1:");
    EXPECT_NE(at, std::string::npos) << line_;
    if (at != std::string::npos) port_ = std::stoi(line_.substr(at + 10));
  }
  std::string url() const { return "grpc://127.0.0.1:" + std::to_string(port_); }
  const std::string& line() const { return line_; }
  Child& child() { return *child_; }

 private:
  std::unique_ptr<Child> child_;
  std::string line_;
  int port_ = 0;
};

class CellCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  std::unique_ptr<Store> Open(const std::string& path) {
    auto s = Store::Open(path, Store::Mode::kOpenExisting);
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return std::move(s).value();
  }
  binpick::testing::TestDir test_dir_{"binpick_cellcli_"};
  const fs::path& dir_ = test_dir_.path();
};

TEST_F(CellCliTest, TheSameSeedsGiveTheSameTrialsThroughTheServerAsInProcess) {
  Server server;
  EXPECT_NE(server.line().find("serving the simulated MuJoCo cell (l_bracket, 9 parts a pile)"),
            std::string::npos)
      << server.line();
  const CliRun remote =
      Binpick("collect " + P("remote.db") + " --trials 4 --seed 21 --cell " + server.url());
  ASSERT_EQ(remote.code, 0) << remote.err;
  const CliRun local = Binpick("collect " + P("local.db") + " --trials 4 --seed 21 --workers 1");
  ASSERT_EQ(local.code, 0) << local.err;
  auto a = Open(P("local.db")), b = Open(P("remote.db"));
  ASSERT_EQ(a->TrialCount(), 4);
  ASSERT_EQ(b->TrialCount(), 4);
  int executed = 0;
  for (int64_t id = 1; id <= 4; ++id) {
    const auto x = a->LoadTrial(id, true), y = b->LoadTrial(id, true);
    ASSERT_TRUE(x && y) << id;
    EXPECT_EQ(y->source, binpick::storage::TrialSource::kSimulated) << id;
    EXPECT_EQ(x->source_detail, y->source_detail) << id;
    ASSERT_TRUE(y->cell_id) << id;  // the store keeps the cell's description
    const auto cell = b->LoadCell(*y->cell_id);
    ASSERT_TRUE(cell);
    EXPECT_EQ(cell->name, "simulated MuJoCo cell");
    EXPECT_EQ(cell->part, "l_bracket");
    EXPECT_EQ(cell->digest, y->pick.cell_digest.empty() ? cell->digest : y->pick.cell_digest);
    EXPECT_EQ(x->pile_seed, y->pile_seed) << id;
    EXPECT_EQ(x->status, y->status) << id;
    ASSERT_TRUE(x->depth && y->depth) << id;
    EXPECT_EQ(x->depth->depth, y->depth->depth) << id;  // the same frame, sample for sample
    EXPECT_EQ(x->candidates.size(), y->candidates.size()) << id;
    EXPECT_EQ(x->chosen_candidate, y->chosen_candidate) << id;
    // the served cell is simulated too: its picks are sensed alike, reading for reading
    EXPECT_EQ(x->outcome, y->outcome) << id;
    EXPECT_EQ(x->true_outcome, y->true_outcome) << id;
    EXPECT_EQ(x->sensed.readings.opening_after_lift, y->sensed.readings.opening_after_lift) << id;
    EXPECT_EQ(x->sensed.margin, y->sensed.margin) << id;
    EXPECT_EQ(x->pick.result, y->pick.result) << id;
    EXPECT_EQ(x->pick.cause, y->pick.cause) << id;
    EXPECT_EQ(x->pick.hand_force, y->pick.hand_force) << id;  // bit for bit
    EXPECT_EQ(x->pick.target_push, y->pick.target_push) << id;
    EXPECT_EQ(x->pick.cell_digest, y->pick.cell_digest) << id;
    EXPECT_EQ(x->contacts.size(), y->contacts.size()) << id;
    ASSERT_EQ(x->poses.size(), y->poses.size()) << id;
    for (size_t k = 0; k < x->poses.size(); ++k)
      EXPECT_EQ(x->poses[k].X_WO_true.has_value(), y->poses[k].X_WO_true.has_value()) << id;
    executed += x->status == binpick::storage::TrialStatus::kExecuted;
  }
  EXPECT_GE(executed, 2);
  // the server tells its operator what it does, a line per pile and per pick
  const std::string first = server.child().Line();
  EXPECT_NE(first.find(" new pile, seed "), std::string::npos) << first;
  const CliRun described = Binpick("cell describe " + server.url());
  ASSERT_EQ(described.code, 0) << described.err;
  EXPECT_NE(described.out.find("health: ready"), std::string::npos) << described.out;
  EXPECT_NE(described.out.find("part l_bracket, 9 parts a pile"), std::string::npos);
}

TEST_F(CellCliTest, AServerKilledMidRunEndsItWithOneLineAndWholeTrials) {
  Server server;
  const std::string store = P("k.db");
  Child collect({"collect", store, "--trials", "200", "--seed", "5", "--cell", server.url()});
  for (int i = 0; i < 1200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    auto s = Store::Open(store, Store::Mode::kOpenExisting);
    if (s && s.value()->TrialCount() >= 1) break;
  }
  server.child().Kill();
  EXPECT_EQ(collect.Wait(), 1);
  auto s = Open(store);
  ASSERT_GE(s->TrialCount(), 1);
  EXPECT_LT(s->TrialCount(), 200);
  EXPECT_TRUE(s->CheckIntegrity()) << s->CheckIntegrity().error();
  for (int64_t id = 1; id <= s->TrialCount(); ++id) {
    const auto t = s->LoadTrial(id);
    ASSERT_TRUE(t) << id;
    if (t->status == binpick::storage::TrialStatus::kExecuted) {
      EXPECT_NE(t->outcome, binpick::storage::Outcome::kUnknown) << id;
      EXPECT_TRUE(t->pick.result.has_value()) << id;
    }
  }
}

TEST_F(CellCliTest, BadCellsAndOptionsAreOneLineErrorsWithNothingWritten) {
  // nobody listens on port 1
  CliRun r = Binpick("collect " + P("a.db") + " --trials 1 --cell grpc://127.0.0.1:1?timeout=1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("cell grpc://127.0.0.1:1?timeout=1: connect: no connection within 1 s"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(P("a.db")));
  r = Binpick("collect " + P("a.db") + " --cell http://127.0.0.1:5");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("not grpc://HOST:PORT or grpcs://HOST:PORT"), std::string::npos) << r.err;
  r = Binpick("cell serve --listen 0.0.0.0:0");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("an address other than the loopback needs a token"), std::string::npos)
      << r.err;
  Server server;
  r = Binpick("collect " + P("a.db") + " --workers 2 --cell " + server.url());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("a remote cell is one cell"), std::string::npos) << r.err;
  r = Binpick("collect " + P("a.db") + " --arm-force-limit 5 --cell " + server.url());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the arm's limits are the cell's"), std::string::npos) << r.err;
  r = Binpick("collect " + P("a.db") + " --part-type flanged_shaft --cell " + server.url());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("has piles of l_bracket"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(P("a.db")));
}

TEST_F(CellCliTest, ATokenGuardsTheServer) {
  const std::string token_file = P("token");
  std::ofstream(token_file) << "0123456789abcdef0123\n";
  Server server({"--token-file", token_file});
  EXPECT_NE(server.line().find("token required"), std::string::npos) << server.line();
  CliRun r = Binpick("cell describe " + server.url());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the cell refused this client"), std::string::npos) << r.err;
  ::setenv("BINPICK_CELL_TOKEN", "0123456789abcdef0123", 1);
  r = Binpick("cell describe " + server.url());
  ::unsetenv("BINPICK_CELL_TOKEN");
  EXPECT_EQ(r.code, 0) << r.err;
}

// The Python template server on a free loopback port, serving `folder`.
Server PythonServer(const std::string& folder) {
  ::setenv("PYTHONPATH", BINPICK_PYTHON_STUBS, 1);
  return Server({BINPICK_RECORDED_CELL, folder, "--listen", "127.0.0.1:0"}, BINPICK_PYTHON);
}

TEST_F(CellCliTest, ThePythonTemplateServesARecordingBackToCollect) {
  const std::string rec = P("rec");
  const CliRun made = Binpick("collect " + P("a.db") + " --trials 3 --seed 31 --record " + rec);
  ASSERT_EQ(made.code, 0) << made.err;
  ASSERT_TRUE(fs::exists(rec + "/piles/0000/capture-0.png"));
  ASSERT_TRUE(fs::exists(rec + "/piles/0000/execute-0.json"));
  {
    // the recording holds the trials stored and no more (collect --record runs in lockstep)
    int captures = 0, executes = 0;
    for (const auto& f : fs::recursive_directory_iterator(rec + "/piles")) {
      const std::string name = f.path().filename().string();
      captures += name.starts_with("capture-") && name.ends_with(".png");
      executes += name.starts_with("execute-");
    }
    auto a = Open(P("a.db"));
    int executed = 0;
    for (int64_t id = 1; id <= a->TrialCount(); ++id)
      executed += a->LoadTrial(id)->status == binpick::storage::TrialStatus::kExecuted;
    EXPECT_EQ(a->TrialCount(), 3);
    EXPECT_EQ(captures, 3);
    EXPECT_EQ(executes, executed);
  }
  // a lab's recording: a real cell
  nlohmann::json cell = nlohmann::json::parse(std::ifstream(rec + "/cell.json"));
  cell["simulated"] = false;
  cell["name"] = "lab cell";
  std::ofstream(rec + "/cell.json") << cell.dump(2);

  Server server = PythonServer(rec);
  EXPECT_NE(server.line().find("recorded cell: serving"), std::string::npos) << server.line();
  const CliRun served = Binpick("collect " + P("b.db") + " --trials 3 --cell " + server.url());
  ASSERT_EQ(served.code, 0) << served.err;
  auto a = Open(P("a.db")), b = Open(P("b.db"));
  ASSERT_EQ(b->TrialCount(), 3);
  int executed = 0;
  for (int64_t id = 1; id <= 3; ++id) {
    const auto x = a->LoadTrial(id, true), y = b->LoadTrial(id, true);
    ASSERT_TRUE(x && y) << id;
    EXPECT_EQ(y->source, binpick::storage::TrialSource::kReal) << id;
    ASSERT_TRUE(y->cell_id) << id;
    EXPECT_EQ(b->LoadCell(*y->cell_id)->name, "lab cell");
    EXPECT_FALSE(b->LoadCell(*y->cell_id)->simulated);
    EXPECT_EQ(y->source_detail.rfind("lab cell, training mode", 0), 0u) << y->source_detail;
    ASSERT_TRUE(x->depth && y->depth);
    EXPECT_EQ(x->depth->depth, y->depth->depth) << id;  // the PNG, sample for sample
    EXPECT_EQ(x->status, y->status) << id;
    EXPECT_EQ(x->chosen_candidate, y->chosen_candidate) << id;
    // the recording keeps what the simulated cell said: its judgement and its exact readings,
    // which the template passes on as a real cell's
    EXPECT_EQ(x->true_outcome.value_or(x->outcome), y->outcome) << id;
    EXPECT_FALSE(y->true_outcome) << id;
    if (x->status == binpick::storage::TrialStatus::kExecuted &&
        x->pick.result != binpick::core::PickResult::kBlocked) {
      ASSERT_TRUE(x->sensed.readings.opening_after_lift && y->sensed.readings.opening_after_lift)
          << id;
      EXPECT_NEAR(*x->sensed.readings.opening_after_lift, *y->sensed.readings.opening_after_lift,
                  0.005)
          << id;  // x's with the width sensor's noise
    }
    EXPECT_EQ(x->pick.result, y->pick.result) << id;
    EXPECT_EQ(x->pick.hand_force, y->pick.hand_force) << id;
    EXPECT_EQ(x->contacts.size(), y->contacts.size()) << id;
    for (const auto& p : y->poses) EXPECT_FALSE(p.X_WO_true) << id;  // no truth from a real cell
    executed += y->status == binpick::storage::TrialStatus::kExecuted;
  }
  EXPECT_GE(executed, 1);
  // past its end the recording says so in one line, and what was served is kept
  const CliRun beyond = Binpick("collect " + P("c.db") + " --trials 9 --cell " + server.url());
  EXPECT_EQ(beyond.code, 1);
  EXPECT_NE(beyond.err.find("all served"), std::string::npos) << beyond.err;
  EXPECT_EQ(std::count(beyond.err.begin(), beyond.err.end(), '\n'), 1) << beyond.err;
}

TEST_F(CellCliTest, ThePythonTemplateRefusesAFolderThatIsNoRecording) {
  fs::create_directories(P("empty"));
  Child child({BINPICK_RECORDED_CELL, P("empty"), "--listen", "127.0.0.1:0"}, BINPICK_PYTHON);
  EXPECT_EQ(child.Line(), "");
  EXPECT_EQ(child.Wait(), 1);
}

}  // namespace
