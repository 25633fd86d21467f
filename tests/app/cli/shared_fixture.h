#pragma once
// A folder of binpick's own making (a store collected by the simulated cell, a demo) shared by
// the tests of many processes. ctest runs every test in a process of its own, so a suite's
// SetUpTestSuite would collect its store once per test; SharedFixture makes it once per build of
// the binpick executable, under a lock, and every later test reads that one.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>

#include "tests/app/cli/cli_runner.h"

namespace binpick::testing {

/// The folder where the fixture `name` is made by running binpick once with each of `commands`,
/// in order, each with every "{dir}" replaced by the folder; the standard output of command k is
/// kept in the folder's out-k.txt. The first process to ask makes it
/// (the others wait on a lock meanwhile); every later one finds it made and reads it. A fixture is
/// made again when the binpick executable or the commands change. A command that fails is a test
/// failure, and the folder returned is then empty: nothing half-made is ever shared. Tests that
/// write must copy what they write to (the folder is shared by every test of the build).
inline std::filesystem::path SharedFixture(const std::string& name,
                                           const std::vector<std::string>& commands) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(BINPICK_TEST_FIXTURE_DIR);
  fs::create_directories(root);
  // what the fixture depends on: the executable that makes it and the commands
  std::string recipe = std::to_string(fs::file_size(BINPICK_EXE)) + " " +
                       std::to_string(fs::last_write_time(BINPICK_EXE).time_since_epoch().count());
  for (const std::string& c : commands) recipe += "\n" + c;
  const fs::path dir = root / (name + "-" + std::to_string(std::hash<std::string>{}(recipe)));
  const fs::path done = dir / ".made";
  const int lock = ::open((root / (name + ".lock")).c_str(), O_RDWR | O_CREAT, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX) != 0) {
    ADD_FAILURE() << "cannot lock " << (root / (name + ".lock"));
    if (lock >= 0) ::close(lock);
    return {};
  }
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }  // closing the descriptor releases the lock
  } unlock{lock};
  if (fs::exists(done)) return dir;
  // made by another build or half-made by a process that was killed: start again
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string file = e.path().filename().string();
    if (e.is_directory() && file.rfind(name + "-", 0) == 0) stale.push_back(e.path());
  }
  for (const fs::path& p : stale) fs::remove_all(p);
  const fs::path partial = root / (name + "-partial");
  fs::create_directories(partial);
  for (size_t k = 0; k < commands.size(); ++k) {
    std::string c = commands[k];
    for (size_t at = c.find("{dir}"); at != std::string::npos; at = c.find("{dir}", at))
      c.replace(at, 5, partial.string());
    const CliRun r = Binpick(c);
    if (r.code != 0) {
      ADD_FAILURE() << "binpick " << c << ": exit " << r.code << "\n" << r.err << r.out;
      fs::remove_all(partial);
      return {};
    }
    std::ofstream(partial / ("out-" + std::to_string(k) + ".txt")) << r.out;
  }
  { std::ofstream(partial / ".made") << recipe << "\n"; }
  fs::rename(partial, dir);
  return dir;
}

/// What command k of the fixture made in `dir` printed (its out-k.txt).
inline std::string FixtureOutput(const std::filesystem::path& dir, int k = 0) {
  std::ifstream in(dir / ("out-" + std::to_string(k) + ".txt"));
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace binpick::testing

namespace binpick::testing {

/// The main job's demo on a small scale (14 training picks, 3 held out, 3-fold cross-validation:
/// demo/store.db, demo/held-out.db and the models), read by the demo's own tests and by the
/// snapshot and report tests; its output in out-0.txt.
inline std::filesystem::path DemoFixture() {
  return SharedFixture("demo", {"demo --out {dir}/demo --trials 14 --test-trials 3 --cv 3"});
}

/// s.db: brackets and shafts, piles picked until empty, cloud and frame perception (trials 1-8,
/// 9-12 and 13-15), read by the failure-analysis tests.
inline std::filesystem::path FailureStoreFixture() {
  return SharedFixture(
      "failures-store",
      {"collect {dir}/s.db --trials 8 --seed 36 --perception cloud --outcome-sensor truth",
       "collect {dir}/s.db --trials 4 --seed 3 --part-type flanged_shaft",
       "collect {dir}/s.db --trials 3 --seed 21 --perception frame --fresh-pile"});
}

/// e.db: one experiment, every phase doubled by --scale 2 (2 baseline picks, 8 and 8 training
/// picks, 2 test picks each); its output in out-0.txt.
inline std::filesystem::path ExperimentFixture() {
  return SharedFixture("experiment-store", {"experiment {dir}/e.db --seed 9 --baseline 1 "
                                            "--svm-train 4 --rf-train 4 --test 1 --scale 2"});
}

}  // namespace binpick::testing
