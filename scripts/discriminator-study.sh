#!/usr/bin/env bash
# The discriminator-mode study of docs/results.md: on TRIALS (default 500) fresh L-bracket piles of seeds
# 8100..., which chose nothing, training-mode picks (the baseline) against picks chosen by an
# SVM and a random forest trained on the failure study's store (scripts/failure-study.sh, seeds
# 6100-6101), each at the threshold set for 85 % cross-validated precision; the SVM also with
# --stop-on-predicted-failure. Each model is trained in its own copy of the training store, so
# no evaluation pick is ever trained on. About 20 min on 2 cores.
# Usage: bash scripts/discriminator-study.sh TRAINING_STORE [OUT_DIR]
#   (OUT_DIR default out/discriminator; BINPICK_EXE names another binpick than build/app/binpick;
#   PART, default l_bracket, the part of the piles; SEED, default 8100, their first seed; ARM,
#   e.g. "--arm-force-limit 0 --collision-stop 0", the simulated arm's limits; TARGET, default
#   0.85, the cross-validated precision each model is set for)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
train_store="${1:?usage: $0 TRAINING_STORE [OUT_DIR]}"
out="${2:-$root/out/discriminator}"
mkdir -p "$out"
trials="${TRIALS:-500}"
seed="${SEED:-8100}"
part="${PART:-l_bracket}"
target="${TARGET:-0.85}"
read -r -a arm <<< "${ARM:-}"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
"$binpick" collect --perception "${PERCEPTION:-cloud}" "$out/baseline.db" --trials "$trials" --fresh-pile --seed "$seed" \
  --part-type "$part" "${arm[@]}" \
  > "$out/baseline.txt"
for kind in svm rf; do
  cp "$train_store" "$out/$kind.db"
  "$binpick" train "$out/$kind.db" --kind "$kind" --target-precision "$target" > "$out/$kind.train.txt"
  "$binpick" pick --perception "${PERCEPTION:-cloud}" "$out/$kind.db" --model 1 --trials "$trials" --fresh-pile --seed "$seed" \
    --part-type "$part" "${arm[@]}" > "$out/$kind.pick.txt"
done
cp "$train_store" "$out/svm-stop.db"
"$binpick" train "$out/svm-stop.db" --kind svm --target-precision "$target" > /dev/null
"$binpick" pick --perception "${PERCEPTION:-cloud}" "$out/svm-stop.db" --model 1 --trials "$trials" --fresh-pile --seed "$seed" \
  --part-type "$part" "${arm[@]}" --stop-on-predicted-failure > "$out/svm-stop.pick.txt"
for f in baseline svm.pick rf.pick svm-stop.pick; do
  echo "== $f"
  sed -n '1p;/stopping on predicted failure/p' "$out/$f.txt"
done
