#!/usr/bin/env bash
# The failure study of docs/results.md ("Why picks fail"): for each part, training-mode picks on
# fresh simulated piles with cloud perception and then with frame perception into one store, the
# failure breakdown of its executed picks, and the repeatability of its first 300 picks (10
# repeats each) with the ceiling of any discriminator. The two parts run side by side (one core
# each); about an hour on 2 cores. Seeds 6100-6201 are used here and for nothing else.
# Usage: bash scripts/failure-study.sh [OUT_DIR]   (default out/failure-study; BINPICK_EXE
# names another binpick than build/app/binpick)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BINPICK_BUILD_DIR:-$root/build}"
out="${1:-$root/out/failure-study}"
binpick="${BINPICK_EXE:-$build/app/binpick}"
mkdir -p "$out"
study() {
  local part="$1" seed="$2"
  local store="$out/$part.db"
  rm -f "$store" "$store-wal" "$store-shm"
  "$binpick" collect "$store" --part-type "$part" --perception cloud --fresh-pile --trials 280 \
    --seed "$seed" > "$out/$part.collect-cloud.txt"
  "$binpick" collect "$store" --part-type "$part" --perception frame --fresh-pile --trials 220 \
    --seed "$((seed + 1))" > "$out/$part.collect-frame.txt"
  "$binpick" failures "$store" > "$out/$part.failures.txt"
  "$binpick" failures "$store" --json > "$out/$part.failures.json"
  "$binpick" repeatability "$store" --trials 300 --repeats 10 --seed "$((seed + 2))" \
    --workers 1 --json > "$out/$part.repeatability.json"
}
study l_bracket 6100 &
study flanged_shaft 6200 &
wait
echo "wrote $out: per part the collect tallies, failures (text and JSON), repeatability JSON"
