#!/usr/bin/env bash
# Configures and builds binpick into build/ (or $BINPICK_BUILD_DIR). Extra arguments go to cmake.
# CI=true turns on -Werror.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BINPICK_BUILD_DIR:-$root/build}"
werror=OFF
[[ "${CI:-}" == "true" ]] && werror=ON
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${BINPICK_BUILD_TYPE:-RelWithDebInfo}" \
  -DBINPICK_WERROR="$werror" "$@"
cmake --build "$build" -j "$(nproc)"
