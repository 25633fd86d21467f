#!/usr/bin/env bash
# The study of docs/results.md#shafts-picked-by-a-model-retrained-on-its-own-picks: one part,
# every stage with PERCEPTION (default frame), each stage on seeds of its own.
#   1. TRAIN (default 1000) training-mode trials on fresh piles of TRAIN_SEED… (model.db).
#   2. Round 1: model 1, an SVM on the paper's features and the grasp's record, trained on them.
#      Each round r then picks VAL (default 500) fresh piles of the r-th of VAL_SEEDS with its
#      model, choosing by score, and sets that model's threshold on those picks for precision
#      TARGET (operating-point), stored as the next model.
#   3. Rounds 2 … (VAL_SEEDS has one seed a round): gradient-boosted trees on the paper's
#      features, the palm's sweep and the grasp's record, trained on every trial the store holds
#      (the training picks and every earlier round's picks), cross-validated threshold for
#      TARGET; then its validation picks and operating point as above.
#   4. The chosen model is the round's model with the threshold that keeps the most of its own
#      validation picks at TARGET. On TRIALS (default 800) piles of TEST_SEED…, used for nothing
#      else: training-mode picks (the baseline) against the chosen model, choosing by score and
#      skipping trials where no candidate is predicted to succeed.
# Defaults: flanged_shaft; seeds 89300 (training), 90300 92000 92500 (three rounds), 91000 (test).
# About 95 min on 2 cores with the defaults.
# Usage: bash scripts/on-policy-study.sh [PART] [OUT_DIR]   (OUT_DIR default out/on-policy-PART;
#   BINPICK_EXE names another binpick than build/app/binpick)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
part="${1:-flanged_shaft}"
out="${2:-$root/out/on-policy-$part}"
train="${TRAIN:-1000}" val="${VAL:-500}" trials="${TRIALS:-800}" target="${TARGET:-0.95}"
train_seed="${TRAIN_SEED:-89300}" test_seed="${TEST_SEED:-91000}"
read -r -a val_seeds <<< "${VAL_SEEDS:-90300 92000 92500}"
# labelled by the simulator's judgement, as the study was measured (OUTCOME_SENSOR=width: as a
# real cell's width check labels them)
common=(--part-type "$part" --fresh-pile --perception "${PERCEPTION:-frame}"
  --outcome-sensor "${OUTCOME_SENSOR:-truth}")
mkdir -p "$out"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm "$out"/*.txt
db="$out/model.db"
echo "training-mode trials" >&2
"$binpick" collect "$db" --trials "$train" --seed "$train_seed" "${common[@]}" > "$out/train.txt"
# "… of which 95.7 % [85.5, 98.8] of 46 succeeded": the validation picks kept at the threshold
kept() {
  local n
  n="$(sed -n 's/.* of \([0-9]*\) succeeded$/\1/p' "$1" | tail -1)"
  echo "${n:-0}"
}
# the model id a command stored: "trained gbt model 3 on …", "stored as model 4 (…)"
stored_id() { sed -n 's/^trained [a-z]* model \([0-9]*\) .*/\1/p; s/^stored as model \([0-9]*\) .*/\1/p' "$1"; }
chosen=0 best=0
for r in "${!val_seeds[@]}"; do
  round=$((r + 1))
  if ((round == 1)); then
    "$binpick" train "$db" --kind svm --grasp-record > "$out/round$round.train.txt"
  elif ! "$binpick" train "$db" --kind gbt --grasp-record --features palm \
    --target-precision "$target" > "$out/round$round.train.txt"; then
    # no cross-validated threshold reaches TARGET (the line above says so): the default
    # threshold, which changes none of the validation picks (choosing by score, the round
    # executes its best candidate whatever the threshold)
    "$binpick" train "$db" --kind gbt --grasp-record --features palm > "$out/round$round.train.txt"
  fi
  model="$(stored_id "$out/round$round.train.txt")"
  echo "round $round: model $model" >&2
  "$binpick" pick "$db" --model "$model" --trials "$val" --seed "${val_seeds[$r]}" \
    --choose-by score "${common[@]}" > "$out/round$round.validation.txt"
  # (no threshold reaching TARGET is a line and exit 1, and no model: this round keeps nothing)
  "$binpick" operating-point "$db" --model "$model" --target-precision "$target" \
    > "$out/round$round.operating-point.txt" || true
  if (($(kept "$out/round$round.operating-point.txt") > best)); then
    best="$(kept "$out/round$round.operating-point.txt")"
    chosen="$(stored_id "$out/round$round.operating-point.txt")"
  fi
done
if ((chosen == 0)); then
  echo "on-policy-study: no round's model reaches precision $target on its validation picks" >&2
  exit 1
fi
echo "held out: the baseline, then model $chosen (keeps $best validation picks)" >&2
"$binpick" collect "$out/baseline.db" --trials "$trials" --seed "$test_seed" "${common[@]}" \
  > "$out/baseline.txt"
"$binpick" pick "$db" --model "$chosen" --trials "$trials" --seed "$test_seed" \
  --stop-on-predicted-failure --choose-by score --baseline "$out/baseline.db" "${common[@]}" \
  > "$out/held-out.pick.txt"
"$binpick" failures "$db" --model "$chosen" > "$out/held-out.failures.txt"
for f in "$out"/round*.txt "$out/baseline.txt" "$out/held-out.pick.txt"; do
  echo "== $(basename "$f" .txt)"
  cat "$f"
done
