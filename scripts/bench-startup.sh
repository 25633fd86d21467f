#!/usr/bin/env bash
# How long the store commands take to start and finish on a small store: the best of 5 runs of
# each (figures in docs/performance.md). Usage: scripts/bench-startup.sh [BINPICK]
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binpick="${1:-$root/build/app/binpick}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
"$binpick" collect --perception "${PERCEPTION:-cloud}" "$dir/s.db" --trials 4 --seed 1 --workers 1 >/dev/null
echo "shared libraries loaded: $(ldd "$binpick" | wc -l)"
best() {  # best of 5 wall times of "$@", in milliseconds
  local b=999999999
  for _ in 1 2 3 4 5; do
    local s e
    s=$(date +%s%N)
    "$@" >/dev/null
    e=$(date +%s%N)
    (( e - s < b )) && b=$(( e - s ))
  done
  echo "$(( b / 1000000 ))"
}
for cmd in "--version" "trials $dir/s.db" "show $dir/s.db 1" "history $dir/s.db 1" \
           "relabel $dir/s.db 1 success --reason bench" "models $dir/s.db" "check $dir/s.db"; do
  # shellcheck disable=SC2086
  echo "binpick $cmd: $(best "$binpick" $cmd) ms (best of 5)" | sed "s|$dir/||g"
done
