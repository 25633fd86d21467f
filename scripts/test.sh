#!/usr/bin/env bash
# README command 2: install what is missing, build, and run every test.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" "$@"
build="${BINPICK_BUILD_DIR:-$root/build}"
# the tests' independent readers (tests/interop: Foxglove's @mcap/core), from their lock file
npm ci --prefix "$build/interop" --no-audit --no-fund --loglevel=error
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
