#!/usr/bin/env bash
# The arm's limits before and after (docs/results.md#the-arms-limits-before-and-after): per part,
# TRIALS (default 300) training-mode trials on fresh piles of seed 9300 (L-brackets) and 9310
# (flanged shafts), once with the simulated arm unlimited (--arm-force-limit 0 --collision-stop 0:
# the palm follows its path whatever it meets) and once with the cell's default limits; then
# `binpick failures` on each store. The same seeds give the same piles and perception in both
# runs, so the two differ only in what the arm does. About 10 min on 2 cores.
# Usage: bash scripts/arm-limits-study.sh [OUT_DIR]
#   (OUT_DIR default out/arm-limits; BINPICK_EXE names another binpick than build/app/binpick)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
out="${1:-$root/out/arm-limits}"
trials="${TRIALS:-300}"
mkdir -p "$out"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
for part in l_bracket:9300 flanged_shaft:9310; do
  name="${part%%:*}" seed="${part##*:}"
  for arm in unlimited limited; do
    limits=()
    [[ "$arm" == unlimited ]] && limits=(--arm-force-limit 0 --collision-stop 0)
    store="$out/$name-$arm.db"
    "$binpick" collect --perception "${PERCEPTION:-cloud}" "$store" --part-type "$name" --trials "$trials" --fresh-pile \
      --seed "$seed" "${limits[@]}" > "$out/$name-$arm.collect.txt"
    "$binpick" failures "$store" > "$out/$name-$arm.failures.txt"
    "$binpick" failures "$store" --json > "$out/$name-$arm.failures.json"
    echo "== $name, arm $arm"
    sed -n '1p' "$out/$name-$arm.collect.txt"
    sed -n '/failures by first cause/,/^result/p' "$out/$name-$arm.failures.txt" | sed '$d'
  done
done
