#pragma once
/// @file
/// The terminal side of long work: a progress line on stderr, and Ctrl-C as a cancel token.
/// The library rooms below (workflows, report, gui) report through ProgressFn and stop on a
/// RunControl's token; only the command line draws and catches signals.

#include <atomic>
#include <chrono>
#include <string>

#include "app/workflows/progress.h"

namespace binpick::app {

/// A progress line on stderr: done/total, an optional tally, the rate and the time left.
/// Quiet when stderr is not a terminal, so logs and pipes stay clean.
class Progress {
 public:
  Progress(std::string what, int total);
  /// Redraws the line; `tally` is appended as is (e.g. "41 % success").
  void Step(int done, const std::string& tally = "");

 private:
  std::string what_;
  int total_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

/// A ProgressFn that draws a Progress line named `what`, its total taken from the reports.
ProgressFn ProgressBar(const std::string& what);

/// While one lives, Ctrl-C sets its token (a second Ctrl-C ends the process at once, as
/// without it). One at a time.
class InterruptToken {
 public:
  InterruptToken();
  ~InterruptToken();
  InterruptToken(const InterruptToken&) = delete;
  InterruptToken& operator=(const InterruptToken&) = delete;
  /// The token a RunControl watches.
  const std::atomic<bool>* token() const;
  bool interrupted() const { return token()->load(); }

 private:
  void (*previous_)(int);
};

/// A RunControl that stops on `interrupt`'s Ctrl-C and draws a Progress line named `what`.
RunControl TerminalControl(const InterruptToken& interrupt, const std::string& what);

}  // namespace binpick::app
