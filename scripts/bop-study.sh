#!/usr/bin/env bash
# The pose accuracy of docs/results.md#pose-accuracy-in-bops-terms: TRIALS (default 40) fresh
# piles of PART on seeds SEED… (default 190000, used for nothing else), collected in training
# mode with each perception of PERCEPTIONS (default "frame cloud"), each store exported as a BOP
# dataset (binpick export --bop) and scored by scripts/bop_metrics.py (MSSD and MSPD average
# recall, as the BOP challenge defines them).
# Usage: bash scripts/bop-study.sh [PART] [OUT_DIR]   (BINPICK_EXE names another binpick)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
part="${1:-l_bracket}"
out="${2:-$root/out/bop-$part}"
trials="${TRIALS:-40}" seed="${SEED:-190000}"
mkdir -p "$out"
for p in ${PERCEPTIONS:-frame cloud}; do
  rm -rf "$out/$p.db" "$out/$p.db-wal" "$out/$p.db-shm" "$out/$p"
  echo "collect: $trials fresh piles of $part, $p perception" >&2
  "$binpick" collect "$out/$p.db" --trials "$trials" --seed "$seed" --fresh-pile \
    --part-type "$part" --perception "$p" > "$out/$p.collect.txt"
  "$binpick" export "$out/$p.db" --bop "$out/$p" > "$out/$p.export.txt"
  echo "$p perception:"
  /usr/bin/python3 "$root/scripts/bop_metrics.py" "$out/$p" | tee "$out/$p.metrics.txt"
  /usr/bin/python3 "$root/scripts/bop_metrics.py" "$out/$p" --json > "$out/$p.metrics.json"
done
echo "done: $out" >&2
