#pragma once
/// @file
/// How long work reports on itself and is told to stop, without writing anywhere: the command
/// line draws a progress bar from the reports and sets the token on Ctrl-C; the GUI draws its
/// own bar and sets the token from its Cancel button.

#include <atomic>
#include <functional>
#include <string>

namespace binpick::app {

/// One report of long work: `done` of `total` units, and a short tally for a person
/// ("12 of 40 picks succeeded"; may be empty).
struct ProgressUpdate {
  int done = 0;
  int total = 0;
  std::string tally;
};

/// Receives progress reports. Who calls it, and on which thread, is said where it is taken.
using ProgressFn = std::function<void(const ProgressUpdate&)>;

/// A run's controls from outside: a token another thread (or a signal handler) sets to stop
/// the run after its current unit of work, and the progress callback.
struct RunControl {
  const std::atomic<bool>* cancel = nullptr;  ///< not owned; null: never cancelled
  ProgressFn progress;                        ///< empty: no reports
  bool cancelled() const { return cancel != nullptr && cancel->load(); }
  void Report(int done, int total, const std::string& tally = "") const {
    if (progress) progress({done, total, tally});
  }
};

}  // namespace binpick::app
