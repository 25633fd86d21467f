#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace binpick::core::internal {

void AbortOnBrokenInvariant(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "binpick: internal invariant broken: %s at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace binpick::core::internal
