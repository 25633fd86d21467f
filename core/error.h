#pragma once
/// @file
/// The three error tiers of binpick (see docs/architecture.md):
/// - a broken invariant aborts: BINPICK_DEMAND;
/// - a bad argument to a public API throws std::invalid_argument naming the value:
///   BINPICK_THROW_UNLESS;
/// - an expected failure is a return value (std::optional or a result struct), never an exception.

#include <sstream>
#include <stdexcept>
#include <string>

namespace binpick::core::internal {

/// Prints `condition` with its location to stderr and aborts. Used by BINPICK_DEMAND.
[[noreturn]] void AbortOnBrokenInvariant(const char* condition, const char* file, int line);

}  // namespace binpick::core::internal

/// Aborts the process when `condition` is false: for invariants of our own code only.
#define BINPICK_DEMAND(condition)                                                        \
  do {                                                                                   \
    if (!(condition)) {                                                                  \
      ::binpick::core::internal::AbortOnBrokenInvariant(#condition, __FILE__, __LINE__); \
    }                                                                                    \
  } while (false)

/// Throws std::invalid_argument with the streamed `message` when `condition` is false.
/// `message` is an ostream expression, e.g. `"margin must be >= 0, got " << margin`, so it
/// cannot be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define BINPICK_THROW_UNLESS(condition, message)       \
  do {                                                 \
    if (!(condition)) {                                \
      std::ostringstream binpick_oss_;                 \
      binpick_oss_ << message;                         \
      throw std::invalid_argument(binpick_oss_.str()); \
    }                                                  \
  } while (false)
// NOLINTEND(bugprone-macro-parentheses)
