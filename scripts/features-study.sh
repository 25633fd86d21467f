#!/usr/bin/env bash
# The feature-set study of docs/results.md: on TRIALS (default 620) fresh piles of seeds SEED...
# (default 70000, used for nothing else), training-mode picks (the baseline) against picks chosen
# by an SVM on the paper's (sum h, sum d) and by one on (sum h, sum d) and the points in the
# palm's sweep (train --features palm), each trained in its own copy of TRAINING_STORE and set
# for TARGET (default 0.85) cross-validated precision, choosing by score and skipping trials
# where no candidate is predicted to succeed. No evaluation pick is ever trained on.
# Usage: bash scripts/features-study.sh TRAINING_STORE [OUT_DIR]
#   (OUT_DIR default out/features; BINPICK_EXE names another binpick than build/app/binpick;
#   PART, default l_bracket; FEATURES, default "paper palm", the sets compared)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
train_store="${1:?usage: $0 TRAINING_STORE [OUT_DIR]}"
out="${2:-$root/out/features}"
mkdir -p "$out"
trials="${TRIALS:-620}"
seed="${SEED:-70000}"
part="${PART:-l_bracket}"
target="${TARGET:-0.85}"
read -r -a sets <<< "${FEATURES:-paper palm}"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
"$binpick" collect --perception "${PERCEPTION:-cloud}" "$out/baseline.db" --trials "$trials" --fresh-pile --seed "$seed" \
  --part-type "$part" > "$out/baseline.txt"
for set in "${sets[@]}"; do
  cp "$train_store" "$out/$set.db"
  "$binpick" train "$out/$set.db" --kind svm --features "$set" --target-precision "$target" \
    > "$out/$set.train.txt"
  "$binpick" pick --perception "${PERCEPTION:-cloud}" "$out/$set.db" --model 1 --trials "$trials" --fresh-pile --seed "$seed" \
    --part-type "$part" --stop-on-predicted-failure --choose-by score > "$out/$set.pick.txt"
done
echo "== baseline"
cat "$out/baseline.txt"
for set in "${sets[@]}"; do
  echo "== $set"
  cat "$out/$set.train.txt" "$out/$set.pick.txt"
done
