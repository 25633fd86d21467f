#!/usr/bin/env bash
# The study of docs/results.md#finding-the-labels-a-cells-sensor-got-wrong, one part:
#   1. TRIALS (default 1100) training-mode trials on fresh piles of SEED…, labelled by the
#      default outcome sensor (width): sensed.db.
#   2. Two copies with 5 % and 15 % of their labels flipped at random (seeded): flip5.db, flip15.db.
#   3. On each of the three, the review queue (binpick suspects, rf out of fold) against the
#      simulator's judgement, and confident learning's prune-by-noise-rate order on the same
#      out-of-fold probabilities (scripts/bench/confident_learning.py).
#   4. The effect on picking: the paper's forest trained on sensed.db's labels as sensed, after
#      the first 10 % of its queue was reviewed by replay (each reviewed trial takes what its
#      replay shows), and on the simulator's judgement; each picks PICKS (default 300) fresh
#      piles of HELD_SEED…, used for nothing else, skipping trials where no candidate is
#      predicted to succeed. Precision is by the simulator's judgement.
# Defaults: l_bracket; seeds 120000 (stores), 120500 (flips), 122000 (held out).
# Usage: bash scripts/label-review-study.sh [PART] [OUT_DIR]  (OUT_DIR default
#   out/label-review-PART; BINPICK_EXE names another binpick than build/app/binpick)
# An interrupted study resumes: each stage leaves OUT_DIR/NAME.done holding the study's
# settings, and a stage whose marker holds the same settings is not run again. FRESH=1 starts
# over.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
py=/usr/bin/python3  # Debian's, with python3-numpy
part="${1:-l_bracket}"
out="${2:-$root/out/label-review-$part}"
trials="${TRIALS:-1100}" picks="${PICKS:-300}"
seed="${SEED:-120000}" flip_seed="${FLIP_SEED:-120500}" held_seed="${HELD_SEED:-122000}"
common=(--part-type "$part" --fresh-pile)
settings="$part trials=$trials picks=$picks seed=$seed flip=$flip_seed held=$held_seed"
mkdir -p "$out"
if [[ "${FRESH:-0}" == 1 || "$(cat "$out/collect.done" 2>/dev/null)" != "$settings" ]]; then
  rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm "$out"/*.txt "$out"/*.json "$out"/*.done
fi
# stage NAME COMMAND…: runs COMMAND unless NAME is done with these settings
stage() {
  local name="$1"
  shift
  if [[ "$(cat "$out/$name.done" 2>/dev/null)" == "$settings" ]]; then
    echo "$name: done before" >&2
    return
  fi
  echo "$name" >&2
  "$@"
  echo "$settings" > "$out/$name.done"
}
collect() {
  rm -f "$out/sensed.db"
  "$binpick" collect "$out/sensed.db" --trials "$trials" --seed "$seed" "${common[@]}" \
    > "$out/collect.txt"
}
stage collect collect

# relabel the trials a JSON list names: [[id, label], …]
relabel_all() {
  local store="$1" list="$2" by="$3" reason="$4"
  "$py" -c 'import json,sys; [print(i, l) for i, l in json.load(open(sys.argv[1]))]' "$list" |
    while read -r id label; do
      "$binpick" relabel "$store" "$id" "$label" --by "$by" --reason "$reason" > /dev/null
    done
}

queue() {  # the queue of $1 into $1.suspects.json, its evaluation into $1.suspects.txt
  local name="$1"
  "$binpick" suspects "$out/$name.db" --top 0 --json --evaluate > "$out/$name.suspects.json"
  "$binpick" suspects "$out/$name.db" --top 10 --evaluate > "$out/$name.suspects.txt"
  "$py" "$root/scripts/bench/confident_learning.py" "$out/$name.suspects.json" \
    > "$out/$name.cl.json"
}

flip() {  # flip $1 % of sensed.db's labels at random into flip$1.db, and rank its queue
  local f="$1"
  rm -f "$out/flip$f.db"
  "$binpick" copy "$out/sensed.db" "$out/flip$f.db" > /dev/null
  "$py" - "$out/sensed.suspects.json" "$f" "$flip_seed" > "$out/flip$f.list.json" <<'PY'
import json, random, sys
rows = json.load(open(sys.argv[1]))["suspects"]
ids = sorted(r["trial"] for r in rows)
label = {r["trial"]: r["label"] for r in rows}
rng = random.Random(int(sys.argv[3]) + int(sys.argv[2]))
chosen = sorted(rng.sample(ids, round(len(ids) * int(sys.argv[2]) / 100)))
print(json.dumps([[i, "failure" if label[i] == "success" else "success"] for i in chosen]))
PY
  relabel_all "$out/flip$f.db" "$out/flip$f.list.json" flip "flipped at random ($f %)"
  queue "flip$f"
}
stage queue-sensed queue sensed
stage flip5 flip 5
stage flip15 flip 15

# the effect on picking: three copies, three forests, the same held-out piles
n="$("$py" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["suspects"]))' \
  "$out/sensed.suspects.json")"
tenth=$(((n + 9) / 10))
review() {  # the first tenth of the queue reviewed by replay: reviewed.db
  rm -f "$out/reviewed.db"
  "$binpick" copy "$out/sensed.db" "$out/reviewed.db" > /dev/null
  "$binpick" suspects "$out/reviewed.db" --top 0 --review-top "$tenth" > "$out/review.txt"
}
truth() {  # every label the simulator's judgement: true.db
  rm -f "$out/true.db"
  "$binpick" copy "$out/sensed.db" "$out/true.db" > /dev/null
  "$py" -c 'import json,sys
rows = json.load(open(sys.argv[1]))["suspects"]
print(json.dumps([[r["trial"], r["true_label"]] for r in rows if r["label"] != r["true_label"]]))' \
    "$out/sensed.suspects.json" > "$out/true.list.json"
  relabel_all "$out/true.db" "$out/true.list.json" truth "the simulator's judgement"
}
pick_with() {  # train the forest on $1.db's labels and pick the held-out piles with it
  local name="$1"
  rm -f "$out/$name-picks.db"
  "$binpick" copy "$out/$name.db" "$out/$name-picks.db" > /dev/null
  "$binpick" train "$out/$name-picks.db" --kind rf > "$out/$name.train.txt"
  model="$(sed -n 's/^trained [a-z]* model \([0-9]*\) .*/\1/p' "$out/$name.train.txt")"
  "$binpick" pick "$out/$name-picks.db" --model "$model" --trials "$picks" --seed "$held_seed" \
    --stop-on-predicted-failure "${common[@]}" > "$out/$name.pick.txt"
}
stage review review
stage truth truth
for name in sensed reviewed true; do
  stage "pick-$name" pick_with "$name"
done
echo "done: $out" >&2
