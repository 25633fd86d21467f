#!/usr/bin/env bash
# The study of docs/results.md#the-operating-point-set-on-the-models-own-picks: per part, a
# training store of TRAIN (default 1500) training-mode trials on fresh piles of TRAIN_SEED…; an
# SVM trained on it (brackets: on the paper's features and the palm's sweep; shafts: on the
# paper's features and the grasp's record, the better of each part on the validation seeds);
# VAL (default 720) piles of VAL_SEED… picked with it, choosing by score (the validation
# picks); its threshold set on those picks for precision 0.95 (binpick operating-point); then,
# on TRIALS piles of TEST_SEED… used for nothing else, training-mode picks (the baseline)
# against the model at that threshold, choosing by score and skipping trials where no candidate
# is predicted to succeed.
# Defaults: l_bracket 82000 / 83000 / 86000, 800 held-out piles;
#           flanged_shaft 84000 / 88000 / 87000, 1000 held-out piles.
# Usage: bash scripts/own-picks-study.sh [PART] [OUT_DIR]
#   (OUT_DIR default out/own-picks-PART; BINPICK_EXE names another binpick than
#   build/app/binpick; TRAIN_DB names an existing training store to copy instead of collecting;
#   TRAIN_SEED, VAL_SEED and TEST_SEED replace the part's seeds; PERCEPTION=frame perceives every
#   pile of every stage by its depth frame instead of by clusters)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
part="${1:-l_bracket}"
out="${2:-$root/out/own-picks-$part}"
case "$part" in
  l_bracket)
    train_seed=82000 val_seed=83000 test_seed=86000 trials="${TRIALS:-800}"
    model_args=(--features palm) ;;
  flanged_shaft)
    train_seed=84000 val_seed=88000 test_seed=87000 trials="${TRIALS:-1000}"
    model_args=(--grasp-record) ;;
  *) echo "part $part: give l_bracket or flanged_shaft" >&2; exit 2 ;;
esac
train_seed="${TRAIN_SEED:-$train_seed}" val_seed="${VAL_SEED:-$val_seed}"
test_seed="${TEST_SEED:-$test_seed}"
perception=(--perception "${PERCEPTION:-cloud}")
train="${TRAIN:-1500}"
val="${VAL:-720}"
target="${TARGET:-0.95}"
mkdir -p "$out"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
if [[ -n "${TRAIN_DB:-}" ]]; then
  cp "$TRAIN_DB" "$out/model.db"
else
  "$binpick" collect "$out/model.db" --part-type "$part" --trials "$train" --fresh-pile \
    --seed "$train_seed" "${perception[@]}" > "$out/train.txt"
fi
"$binpick" train "$out/model.db" --kind svm "${model_args[@]}" > "$out/model.train.txt"
"$binpick" pick "$out/model.db" --part-type "$part" --model 1 --trials "$val" --fresh-pile \
  --seed "$val_seed" --choose-by score "${perception[@]}" > "$out/validation.pick.txt"
"$binpick" operating-point "$out/model.db" --model 1 --target-precision "$target" \
  > "$out/operating-point.txt"
"$binpick" collect "$out/baseline.db" --part-type "$part" --trials "$trials" --fresh-pile \
  --seed "$test_seed" "${perception[@]}" > "$out/baseline.txt"
"$binpick" pick "$out/model.db" --part-type "$part" --model 2 --trials "$trials" --fresh-pile \
  --seed "$test_seed" --stop-on-predicted-failure --choose-by score "${perception[@]}" > "$out/held-out.pick.txt"
"$binpick" failures "$out/model.db" --model 2 > "$out/held-out.failures.txt"
for f in model.train operating-point baseline held-out.pick; do
  echo "== $f"; cat "$out/$f.txt"
done
