#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the main job.
# For now the main job is `binpick demo`: training-mode picks on the simulated MuJoCo cell written
# as trials into out/demo/store.db, both discriminators trained into that store, their metrics
# printed (6 to 7 minutes on 2 cores). The GUI and the headless report come with their issues.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
build="${BINPICK_BUILD_DIR:-$root/build}"
exec "$build/app/binpick" demo --out "${BINPICK_OUT:-$root/out/demo}" "$@"
