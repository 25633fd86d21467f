#!/usr/bin/env bash
# The cost of the cell protocol: the same training-mode trials (one worker, a fresh pile each)
# in process and through `binpick cell serve` on the loopback, alternating, ROUNDS times each.
# Usage: scripts/cell-bench.sh [TRIALS] [ROUNDS]   (docs/performance.md)
# PERCEPTION (default cloud: the perception its documented figures were measured with).
set -euo pipefail
trials=${1:-12}
rounds=${2:-3}
bin=${BINPICK:-build/app/binpick}
dir=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; rm -rf "$dir"' EXIT
"$bin" cell serve --listen 127.0.0.1:0 >"$dir/serve.log" 2>&1 &
server=$!
for _ in $(seq 50); do grep -q "serving" "$dir/serve.log" 2>/dev/null && break; sleep 0.1; done
url="grpc://$(grep -o '127.0.0.1:[0-9]*' "$dir/serve.log")"
seconds() {  # wall time of one collect [s]
  local start end
  start=$(date +%s.%N)
  "$bin" collect --perception "${PERCEPTION:-cloud}" "$dir/$1.db" --trials "$trials" --seed 80000 --fresh-pile --workers 1 "${@:2}" >/dev/null
  end=$(date +%s.%N)
  echo "$end - $start" | bc
}
for r in $(seq "$rounds"); do
  a=$(seconds "local$r")
  b=$(seconds "remote$r" --cell "$url")
  printf 'round %d: %d trials in process %.2f s, through %s %.2f s (%+.1f %%)\n' \
    "$r" "$trials" "$a" "$url" "$b" "$(echo "100 * ($b - $a) / $a" | bc -l)"
done
