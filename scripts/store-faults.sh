#!/usr/bin/env bash
# Fault injection into the store: runs collect, relabel, copy and train with one of the store's
# calls failing (write, pwrite, writev, fsync, fdatasync and open with EIO, connect refused, a
# send or recv that drops the connection; tests/faults/fault_shim.cc over libfiu's POSIX
# wrappers), on SQLite and, with a PostgreSQL URL, on PostgreSQL. Each command is first run
# clean under the shim, which counts its store calls M; then once with call k failing for each
# of RUNS positions k spread evenly through 0 … M − 1, and RUNS times with every call failing
# with PROBABILITY (seeds 1 … RUNS). After each run, with no faults, it checks that
#   - the run ended with exit 0, or exit 1 and one line on stderr ("binpick: error: ...");
#   - `binpick check` passes on the store it wrote;
#   - nothing it reported written is lost: a collect that succeeded added its trials, a relabel
#     that succeeded left its label (and the label's history as long as its version), a copy that
#     succeeded holds the source's trials, a train that succeeded added its model; one that
#     failed added no half of it (at most its whole trials, the label old or new, the copy
#     complete or empty).
# Prints one line a run and a summary; exits 1 on the first broken expectation.
#
#   bash scripts/store-faults.sh BUILD_DIR WORK_DIR [RUNS] [PROBABILITY] [POSTGRES_URL]
#
# RUNS (default 3) of each kind a command and a back end; PROBABILITY (default 0.02). POSTGRES_URL: a database URL of a server whose
# role may create databases (the tests' cluster, $BINPICK_TEST_POSTGRES).
set -uo pipefail
build="$1"
work="$2"
per="${3:-3}"
probability="${4:-0.02}"
pg="${5:-}"
binpick="$build/app/binpick"
shim="$build/tests/libbinpick_fault_shim.so"
# the shim first: its constructor must run after the wrappers have found the functions they wrap
preload="$shim:/usr/lib/fiu/fiu_posix_preload.so"
[[ -x "$binpick" && -f "$shim" && -f /usr/lib/fiu/fiu_posix_preload.so ]] || {
  echo "store-faults: needs $binpick, $shim and fiu-utils' fiu_posix_preload.so" >&2
  exit 1
}
rm -rf "$work"
mkdir -p "$work"
log="$work/faults.log"
runs=0 hit=0 failed=0 injected=0

fail() {
  echo "store-faults: $*" >&2
  exit 1
}
count() {  # trials or models of a store, as JSON listings say
  "$binpick" "$1" --json "$2" | python3 -c 'import json,sys; print(len(json.load(sys.stdin)))'
}
label_of() {  # trial 1's label and version
  "$binpick" show --json "$1" 1 | python3 -c \
    'import json,sys; t=json.load(sys.stdin); print(t["label"], t["label_version"])'
}
history_length() {
  "$binpick" history --json "$1" 1 | python3 -c 'import json,sys; print(len(json.load(sys.stdin)))'
}
# a fresh store named NAME holding the base trials: a file, or a new database on the server
fresh() {
  local backend="$1" name="$2"
  if [[ "$backend" == sqlite ]]; then
    cp "$work/base.db" "$work/$name.db"
    echo "$work/$name.db"
  else
    local db="faults_${name}_$$"
    PGOPTIONS="-c client_min_messages=warning" psql -q "$pg" -c "DROP DATABASE IF EXISTS $db" \
      -c "CREATE DATABASE $db" >/dev/null || fail "createdb $db"
    local url="${pg/\/\/\/postgres/\/\/\/$db}"
    "$binpick" copy "$work/base.db" "$url" >/dev/null || fail "copy the base store to $db"
    echo "$url"
  fi
}
empty() {  # a location with no store yet
  local backend="$1" name="$2"
  if [[ "$backend" == sqlite ]]; then
    echo "$work/$name.db"
  else
    local db="faults_${name}_$$"
    PGOPTIONS="-c client_min_messages=warning" psql -q "$pg" -c "DROP DATABASE IF EXISTS $db" \
      -c "CREATE DATABASE $db" >/dev/null || fail "createdb $db"
    echo "${pg/\/\/\/postgres/\/\/\/$db}"
  fi
}
# the store calls a clean run of binpick ARGS makes (under the shim, none failing)
calls() {
  : >"$log"
  env LD_PRELOAD="$preload" BINPICK_FAULT_AT=-1 BINPICK_FAULT_SEED=0 BINPICK_FAULT_PROBABILITY=0 \
    BINPICK_FAULT_LOG="$log" "$binpick" "$@" >/dev/null 2>"$work/err" || fail "$* (no fault): $(cat "$work/err")"
  awk '/^injected/ {print $4}' "$log" | tail -1
}
# runs binpick ARGS with faults as $mode says ("at K": call K fails; "seed S": each call fails
# with PROBABILITY, drawn from seed S); sets $code and $err
faulty() {
  local what
  : >"$log"
  if [[ $mode == at* ]]; then
    what="BINPICK_FAULT_AT=${mode#at }"
  else
    what="BINPICK_FAULT_SEED=${mode#seed }"
  fi
  # a run that hangs is a failure too: it ends after 120 s
  env LD_PRELOAD="$preload" "$what" BINPICK_FAULT_PROBABILITY="$probability" \
    BINPICK_FAULT_LOG="$log" timeout 120 "$binpick" "$@" >"$work/out" 2>"$work/err"
  code=$?
  ((code == 124)) && fail "$* ($mode): no end within 120 s after $(grep '^fault ' "$log" | tr '\n' ' ')"
  err="$(cat "$work/err")"
  local n
  n=$(grep -c '^fault ' "$log")
  runs=$((runs + 1))
  injected=$((injected + n))
  ((n > 0)) && hit=$((hit + 1))
  ((code == 1)) && failed=$((failed + 1))
  if ((code != 0 && code != 1)); then
    fail "$* ($mode): exit $code, stderr: $err"
  fi
  if ((code == 1)); then
    [[ $(wc -l <"$work/err") -eq 1 && "$err" == "binpick: error: "* ]] ||
      fail "$* ($mode): exit 1 without one error line: $err"
  fi
  printf '%-10s %-9s %-8s exit %s, %s faults %s%s\n' "$backend" "$mode" "$1" "$code" "$n" \
    "$(grep '^fault ' "$log" | cut -d' ' -f2 | tr '\n' ' ')" \
    "$( ((code == 1)) && echo "| ${err#binpick: error: }" | cut -c1-100)"
}
check() {
  "$binpick" check "$1" >/dev/null 2>"$work/check-err" || fail "check $1 after $2: $(cat "$work/check-err")"
}

# the base store: 12 training-mode trials of fresh piles, no faults
"$binpick" collect "$work/base.db" --trials 12 --seed 3 --fresh-pile --perception cloud \
  --workers 1 >/dev/null || fail "collect the base store"
base_trials=$(count trials "$work/base.db")

backends=(sqlite)
[[ -n "$pg" ]] && backends+=(postgresql)
for backend in "${backends[@]}"; do
  # the modes of this back end's runs: faults at spread positions of each command's calls
  # (counted below, per command), then seeded ones
  for kind in collect relabel copy train; do
    case $kind in
      collect) args=(--trials 2 --seed 100 --fresh-pile --perception cloud --workers 1) ;;
      relabel) args=() ;;
      copy) args=() ;;
      train) args=(--kind svm --cv 0) ;;
    esac
    # a clean run counts the calls
    store=$(fresh "$backend" "${kind}0") || exit 1
    case $kind in
      collect) m=$(calls collect "$store" "${args[@]}") || exit 1 ;;
      relabel) m=$(calls relabel "$store" 1 success --by faults) || exit 1 ;;
      copy)
        target=$(empty "$backend" "copied0") || exit 1
        m=$(calls copy "$store" "$target") || exit 1
        ;;
      train) m=$(calls train "$store" "${args[@]}") || exit 1 ;;
    esac
    [[ "$m" =~ ^[0-9]+$ ]] || fail "$kind: the clean run counted no store calls"
    modes=()
    for i in $(seq 1 "$per"); do modes+=("at $(((2 * i - 1) * m / (2 * per)))"); done
    for i in $(seq 1 "$per"); do modes+=("seed $i"); done
    r=0
    for mode in "${modes[@]}"; do
      r=$((r + 1))
      case $kind in
        collect)
          # all its trials or, after an error, a whole prefix of them
          store=$(fresh "$backend" "collect$r") || exit 1
          faulty collect "$store" "${args[@]}"
          check "$store" collect
          n=$(count trials "$store")
          if ((code == 0)); then
            ((n == base_trials + 2)) || fail "collect said it wrote 2 trials; the store holds $n, not $((base_trials + 2))"
          else
            ((n >= base_trials && n <= base_trials + 2)) || fail "a failed collect left $n trials"
          fi
          ;;
        relabel)
          # the new label and its history, or the old label
          store=$(fresh "$backend" "relabel$r") || exit 1
          read -r before version_before < <(label_of "$store")
          new=success
          [[ "$before" == success ]] && new=failure
          faulty relabel "$store" 1 "$new" --reason "fault run $r" --by faults
          check "$store" relabel
          read -r after version_after < <(label_of "$store")
          if ((code == 0)); then
            [[ "$after" == "$new" ]] || fail "relabel said $new; trial 1 is $after"
          else
            [[ "$after" == "$before" || "$after" == "$new" ]] || fail "a failed relabel left $after"
          fi
          h=$(history_length "$store")
          ((h == version_after + 1)) || fail "trial 1 has label version $version_after and $h history entries"
          ;;
        copy)
          # the whole store, or nothing at the destination
          source=$(fresh "$backend" "source$r") || exit 1
          target=$(empty "$backend" "copy$r") || exit 1
          faulty copy "$source" "$target"
          if ((code == 0)); then
            check "$target" copy
            n=$(count trials "$target")
            ((n == base_trials)) || fail "copy said it copied; the copy holds $n of $base_trials trials"
          elif "$binpick" trials --json "$target" >"$work/listing" 2>/dev/null; then
            n=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))))' "$work/listing")
            ((n == 0 || n == base_trials)) || fail "a failed copy left $n of $base_trials trials"
          fi
          ;;
        train)
          # a model with its predictions, or none
          store=$(fresh "$backend" "train$r") || exit 1
          models_before=$(count models "$store")
          faulty train "$store" "${args[@]}"
          check "$store" train
          m2=$(count models "$store")
          if ((code == 0)); then
            ((m2 == models_before + 1)) || fail "train said it stored a model; the store has $m2 models"
          fi
          ;;
      esac
    done
  done
done
echo "store-faults: $runs runs, $hit with faults injected ($injected faults in all; half at spread positions," \
  "half with probability $probability); $failed ended with a one-line error, $((hit - failed)) survived" \
  "their faults and succeeded; every store checked, nothing reported written lost"
