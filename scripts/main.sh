#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the main job.
# The main job: `binpick demo` (training-mode picks through the live pipeline on the simulated
# MuJoCo cell, every trial written into out/demo/store.db, both discriminators trained into that
# store, their metrics printed; about 10 minutes on 2 cores), the failure breakdown of its picks
# (`binpick failures`), then `binpick report` writes the headless snapshot report of that
# store to out/demo/report/index.html (about 20 s); where there is a display the workbench GUI
# then opens on the store.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
build="${BINPICK_BUILD_DIR:-$root/build}"
out="${BINPICK_OUT:-$root/out/demo}"
"$build/app/binpick" demo --out "$out" "$@"
# why the demo's picks failed: result kind x first cause x pose x prediction (docs/failures.md)
"$build/app/binpick" failures "$out/store.db"
"$build/app/binpick" report "$out/store.db" --out "$out/report"
echo "the report: $out/report/index.html (open it in a browser; no server needed)"
if [[ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]]; then
  exec "$build/app/binpick" gui "$out/store.db"
fi
echo "no display: the GUI was not opened (binpick gui $out/store.db where there is one)"
