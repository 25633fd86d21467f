#pragma once
/// @file
/// A progress line on stderr for long work: done/total, an optional tally, the rate and the
/// time left. Quiet when stderr is not a terminal, so logs and pipes stay clean.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace binpick::app {

class Progress {
 public:
  Progress(std::string what, int total)
      : what_(std::move(what)),
        total_(total),
        tty_(::isatty(2) != 0),
        start_(std::chrono::steady_clock::now()) {}
  /// Redraws the line; `tally` is appended as is (e.g. "41 % success").
  void Step(int done, const std::string& tally = "") {
    if (!tty_) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double rate = elapsed > 0 ? done / elapsed : 0;
    const double left = rate > 0 ? (total_ - done) / rate : 0;
    const int width = 24;
    const int filled = total_ > 0 ? width * done / total_ : width;
    std::string bar(filled, '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %d/%d%s%s  %.1f/s  %.0f s left   ", what_.c_str(), bar.c_str(),
                 done, total_, tally.empty() ? "" : "  ", tally.c_str(), rate, left);
    if (done >= total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  std::string what_;
  int total_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace binpick::app
