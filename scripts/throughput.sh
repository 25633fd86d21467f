#!/usr/bin/env bash
# Trials an hour of `binpick collect` with 1 worker and with every core, on the same seeds:
# the stores must hold the same trials (their digests are printed), the rates differ.
# Usage: scripts/throughput.sh [TRIALS] [SEED] [PART]   (defaults: 100 7 l_bracket)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
cd "$(dirname "$0")/.."
trials=${1:-100}
seed=${2:-7}
part=${3:-l_bracket}
bin=build/app/binpick
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cores=$(nproc)
for w in 1 "$cores"; do
  "$bin" collect --perception "${PERCEPTION:-cloud}" "$dir/w$w.db" --trials "$trials" --seed "$seed" --part-type "$part" --workers "$w" |
    head -1 | sed "s|^|workers $w: |"
  sqlite3 "$dir/w$w.db" "SELECT id, pile_seed, pile_pick, status, outcome, result FROM trials ORDER BY id" |
    md5sum | sed "s|^|  trials digest |"
done
