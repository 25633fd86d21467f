#include "app/cli/terminal.h"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>

namespace binpick::app {

Progress::Progress(std::string what, int total)
    : what_(std::move(what)),
      total_(total),
      tty_(::isatty(2) != 0),
      start_(std::chrono::steady_clock::now()) {}

void Progress::Step(int done, const std::string& tally) {
  if (!tty_) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0;
  const double left = rate > 0 ? (total_ - done) / rate : 0;
  const int width = 24;
  const int filled = total_ > 0 ? width * std::min(done, total_) / total_ : width;
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r%s [%s] %d/%d%s%s  %.1f/s  %.0f s left   ", what_.c_str(), bar.c_str(),
               done, total_, tally.empty() ? "" : "  ", tally.c_str(), rate, left);
  if (done >= total_) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

ProgressFn ProgressBar(const std::string& what) {
  auto bar = std::make_shared<std::optional<Progress>>();
  auto total = std::make_shared<int>(-1);
  return [bar, total, what](const ProgressUpdate& u) {
    if (!*bar || *total != u.total) {
      bar->emplace(what, u.total);
      *total = u.total;
    }
    (*bar)->Step(u.done, u.tally);
  };
}

namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void OnInterrupt(int) {
  g_interrupted = true;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
}

}  // namespace

InterruptToken::InterruptToken() {
  g_interrupted = false;
  previous_ = std::signal(SIGINT, OnInterrupt);
}

InterruptToken::~InterruptToken() { std::signal(SIGINT, previous_); }

const std::atomic<bool>* InterruptToken::token() const { return &g_interrupted; }

RunControl TerminalControl(const InterruptToken& interrupt, const std::string& what) {
  return RunControl{interrupt.token(), ProgressBar(what)};
}

}  // namespace binpick::app
