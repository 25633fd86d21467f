#!/usr/bin/env bash
# The whole suite under AddressSanitizer and UndefinedBehaviorSanitizer: a Debug build in
# build-asan/ (or $BINPICK_BUILD_DIR) with -DBINPICK_SANITIZE="address;undefined", then every test.
# Any ASan, UBSan or LeakSanitizer report fails its test; tests/lsan.supp names the third-party
# modules whose leaks LeakSanitizer may ignore (never binpick's). Extra arguments go to ctest
# (e.g. -R RenderCli).
#   bash scripts/sanitize.sh              # the build about 30 min on 2 cores (minutes with
#                                         # ccache), the tests about 75 min; the Debug
#                                         # build runs the simulated cell ~14x slower
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BINPICK_BUILD_DIR:-$root/build-asan}"
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DBINPICK_SANITIZE="address;undefined" -DBINPICK_BUILD_BENCHMARKS=OFF -DBINPICK_WERROR=ON
cmake --build "$build" -j "$(nproc)"
# halt on the first report of either sanitizer, in every process the tests start (binpick
# itself, the collectors, the cell servers), and say where
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:verify_asan_link_order=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp:print_suppressions=1"
# Mesa's software GL driver, loaded with the first EGL display and unloaded with the last, kept
# loaded: unloaded, the blocks its globals held look leaked at exit (two of 56 bytes in every
# process that drew), with stacks LeakSanitizer cannot name (the module is gone)
driver="/usr/lib/$(gcc -print-multiarch)/dri/swrast_dri.so"
[[ -f "$driver" ]] && export LD_PRELOAD="$driver${LD_PRELOAD:+:$LD_PRELOAD}"
start=$(date +%s)
status=0
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 1800 "$@" || status=$?
echo "sanitizer suite: $(( $(date +%s) - start )) s of tests, exit $status"
exit "$status"
