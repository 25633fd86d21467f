#!/usr/bin/env bash
# The own-part study of docs/results.md#parts-of-ones-own: a part no one on the team designed,
# from a mesh a Debian package ships, taken from its mesh to held-out picking figures through
# the README's commands only. SHAPE (default cylinder) is one of PrusaSlicer's shapes
# (Debian's prusa-slicer package, /usr/share/PrusaSlicer/shapes/SHAPE.stl, millimetres, AGPL-3);
# the package is fetched with apt-get download and unpacked into OUT, never installed or
# committed. Steps:
#   1. binpick part new (units mm) and binpick part check;
#   2. pose accuracy with both perceptions on the pose benchmark's piles (PILES, default 20);
#   3. TRAIN (default 300) training-mode trials on fresh piles of seeds 140000…;
#   4. a random forest trained on them at the 85 % cross-validated precision operating point;
#   5. HELD (default 200) fresh piles of seeds 142000…, never used for choosing anything, picked
#      in training mode (the baseline) and by the forest.
# About 20 min a shape on 2 cores. Usage: bash scripts/own-part-study.sh [SHAPE] [OUT_DIR]
#   (OUT_DIR default out/own-part-SHAPE; BINPICK_EXE and BINPICK_POSE_BENCH name other binaries;
#   MESH a mesh file to use instead of PrusaSlicer's, with UNITS, default mm)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${BINPICK_EXE:-$root/build/app/binpick}"
pose_bench="${BINPICK_POSE_BENCH:-$root/build/bench/binpick_pose_bench}"
shape="${1:-cylinder}"
out="${2:-$root/out/own-part-$shape}"
train="${TRAIN:-300}"
held="${HELD:-200}"
piles="${PILES:-20}"
mkdir -p "$out"
mesh="${MESH:-}"
if [[ -z "$mesh" ]]; then
  mesh="$out/prusa-slicer/usr/share/PrusaSlicer/shapes/$shape.stl"
  if [[ ! -f "$mesh" ]]; then
    (cd "$out" && apt-get download prusa-slicer >/dev/null && dpkg -x prusa-slicer_*.deb prusa-slicer)
  fi
fi
part="$out/part/$shape.json"
"$binpick" part new "$mesh" --name "$shape" --units "${UNITS:-mm}" --out "$out/part" --force \
  > "$out/part-new.txt"
"$binpick" part check "$part" > "$out/part-check.txt"
"$pose_bench" "$piles" "$part" > "$out/pose-cloud.txt"
"$pose_bench" "$piles" "$part" --frame > "$out/pose-frame.txt"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm
"$binpick" collect "$out/training.db" --trials "$train" --fresh-pile --seed 140000 \
  --part-type "$part" > "$out/training.txt"
"$binpick" collect "$out/baseline.db" --trials "$held" --fresh-pile --seed 142000 \
  --part-type "$part" > "$out/baseline.txt"
cp "$out/training.db" "$out/model.db"
"$binpick" train "$out/model.db" --kind rf --target-precision 0.85 > "$out/train.txt"
"$binpick" pick "$out/model.db" --model 1 --trials "$held" --fresh-pile --seed 142000 \
  --part-type "$part" > "$out/model.txt"
for f in part-new part-check; do echo "== $f"; cat "$out/$f.txt"; done
for f in pose-cloud pose-frame; do echo "== $f"; grep -E "within 5 mm|accepted" "$out/$f.txt"; done
for f in training baseline train model; do echo "== $f"; head -3 "$out/$f.txt"; done
