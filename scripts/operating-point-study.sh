#!/usr/bin/env bash
# The operating-point study of docs/results.md: models trained on the failure study's L-bracket
# store (scripts/failure-study.sh, seeds 6100-6101), each at its learner's default threshold and
# at thresholds set for 80, 85 and 90 % cross-validated precision, then evaluated once on
# held-out picks of the same recipe on seeds 7100-7101, which chose nothing.
# Usage: bash scripts/operating-point-study.sh TRAINING_STORE [OUT_DIR]
#   (OUT_DIR default out/operating-point; BINPICK_EXE names another binpick than build/app/binpick)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
train_store="${1:?usage: $0 TRAINING_STORE [OUT_DIR]}"
out="${2:-$root/out/operating-point}"
mkdir -p "$out"
held="$out/held-out.db"
if [[ ! -f "$held" ]]; then
  "$binpick" collect "$held" --part-type l_bracket --perception cloud --fresh-pile --trials 280 \
    --seed 7100 > "$out/held-out.collect-cloud.txt"
  "$binpick" collect "$held" --part-type l_bracket --perception frame --fresh-pile --trials 220 \
    --seed 7101 > "$out/held-out.collect-frame.txt"
fi
"$binpick" export "$train_store" --features "$out/train.csv" > /dev/null
"$binpick" export "$held" --features "$out/held-out.csv" > /dev/null
for kind in svm rf gbt; do
  for target in default 0.8 0.85 0.9; do
    name="$kind-$target"
    args=()
    [[ "$target" != default ]] && args=(--target-precision "$target")
    if ! "$binpick" train --kind "$kind" --data "$out/train.csv" --out "$out/$name.bpm" \
        "${args[@]}" > "$out/$name.train.txt" 2>&1; then
      echo "$name: $(tail -1 "$out/$name.train.txt")"
      continue
    fi
    echo "$name: $(grep 'decision threshold' "$out/$name.train.txt" | sed 's/^ *//')"
    "$binpick" evaluate --model "$out/$name.bpm" --data "$out/held-out.csv" |
      grep -E 'stopping|rate of predicting|accuracy' | sed 's/^ */  held out: /'
  done
done
