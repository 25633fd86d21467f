#!/usr/bin/env bash
# The study of docs/results.md#emptying-bins: BINS (default 100) held-out bins of PART, picked
# until each ended (binpick clear), in training mode and with the forest MODEL_STORE's model
# MODEL (default: the forest trained on the true labels of scripts/label-review-study.sh), on
# bin seeds SEED… (default 130000) used for nothing else. Prints each run's figures
# (binpick bins) and its failures by first cause (binpick failures).
# Usage: bash scripts/bin-clearing-study.sh [PART] [OUT_DIR]  (BINPICK_EXE names another
#   binpick than build/app/binpick; MODES="training model" the runs to make; CLEAR_ARGS the
#   options clear takes besides, default --incremental)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
part="${1:-l_bracket}"
out="${2:-$root/out/bin-clearing-$part}"
bins="${BINS:-100}" seed="${SEED:-130000}"
model_store="${MODEL_STORE:-$root/out/label-review-$part/true-picks.db}" model="${MODEL:-1}"
read -r -a clear_args <<< "${CLEAR_ARGS---incremental}"
mkdir -p "$out"
for m in ${MODES:-training model}; do
  rm -f "$out/$m.db" "$out/$m.db-wal" "$out/$m.db-shm"
  args=()
  if [[ "$m" == model ]]; then
    # the model's own store holds it; its copy takes the bins' trials
    "$binpick" copy "$model_store" "$out/$m.db" > /dev/null
    args=(--model "$model")
  fi
  echo "clear: $bins bins, $m" >&2
  "$binpick" clear "$out/$m.db" --bins "$bins" --seed "$seed" --part-type "$part" "${args[@]}" \
    "${clear_args[@]}" \
    > "$out/$m.clear.txt"
  "$binpick" bins "$out/$m.db" > "$out/$m.bins.txt"
  "$binpick" bins "$out/$m.db" --json > "$out/$m.bins.json"
  "$binpick" failures "$out/$m.db" --bins > "$out/$m.failures.txt"
done
echo "done: $out" >&2
