#!/usr/bin/env bash
# The discriminator study of docs/results.md on the cell whose gripper closes at its speed: per
# part, a training store of TRAIN (default 1500) training-mode trials on fresh piles of seeds
# TRAIN_SEED...; the SVM on the paper's (sum h, sum d) set for the highest cross-validated
# precision of 0.85, 0.8, 0.75, 0.7 that `train` reaches on that store alone; then, on TRIALS
# (default 720) fresh piles of seeds TEST_SEED... (used for nothing else), training-mode picks
# (the baseline) against the SVM choosing by score and skipping trials where no candidate is
# predicted to succeed. Defaults: l_bracket 82000 / 83000, flanged_shaft 84000 / 85000.
# Usage: bash scripts/gripper-study.sh [PART] [OUT_DIR]
#   (OUT_DIR default out/gripper-PART; BINPICK_EXE names another binpick than build/app/binpick)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
part="${1:-l_bracket}"
out="${2:-$root/out/gripper-$part}"
case "$part" in
  l_bracket) train_seed="${TRAIN_SEED:-82000}" test_seed="${TEST_SEED:-83000}" ;;
  flanged_shaft) train_seed="${TRAIN_SEED:-84000}" test_seed="${TEST_SEED:-85000}" ;;
  *) train_seed="${TRAIN_SEED:?TRAIN_SEED for $part}" test_seed="${TEST_SEED:?TEST_SEED for $part}" ;;
esac
train="${TRAIN:-1500}"
trials="${TRIALS:-720}"
mkdir -p "$out"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
"$binpick" collect --perception "${PERCEPTION:-cloud}" "$out/train.db" --part-type "$part" --trials "$train" --fresh-pile \
  --seed "$train_seed" > "$out/train.txt"
"$binpick" failures "$out/train.db" > "$out/train.failures.txt"
# the operating point, chosen on the training store's cross-validation alone
target=""
for p in 0.85 0.8 0.75 0.7; do
  cp "$out/train.db" "$out/svm.db"
  if "$binpick" train "$out/svm.db" --kind svm --target-precision "$p" > "$out/svm.train.txt" 2>&1; then
    target="$p"
    break
  fi
done
[ -n "$target" ] || { cat "$out/svm.train.txt"; exit 1; }
"$binpick" collect --perception "${PERCEPTION:-cloud}" "$out/baseline.db" --part-type "$part" --trials "$trials" --fresh-pile \
  --seed "$test_seed" > "$out/baseline.txt"
"$binpick" pick --perception "${PERCEPTION:-cloud}" "$out/svm.db" --part-type "$part" --model 1 --trials "$trials" --fresh-pile \
  --seed "$test_seed" --stop-on-predicted-failure --choose-by score > "$out/svm.pick.txt"
"$binpick" failures "$out/svm.db" --model 1 > "$out/svm.failures.txt"
echo "== $part: training store"; cat "$out/train.txt"
echo "== the SVM, set for $target"; cat "$out/svm.train.txt"
echo "== baseline"; cat "$out/baseline.txt"
echo "== the SVM's picks"; cat "$out/svm.pick.txt"
