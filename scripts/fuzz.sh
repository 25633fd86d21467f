#!/usr/bin/env bash
# Builds binpick's libFuzzer targets with clang, AddressSanitizer and UBSan (in build-fuzz/) and
# runs each for SECONDS (default 600). A crash stops that target; its input is kept in
# build-fuzz/crashes/TARGET/ and the script exits 1 (make it a regression test).
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
#   targets: cell-client cell-server mesh-stl mesh-ply cloud-pcd cloud-ply feature-csv model
#            grasps-json cell-json import-meta mcap (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(cell-client cell-server mesh-stl mesh-ply cloud-pcd cloud-ply
                                     feature-csv model grasps-json cell-json import-meta mcap)
out=build-fuzz
if [ ! -f "$out/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$out" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DBINPICK_FUZZ=ON -DBINPICK_SANITIZE="address;undefined" \
    -DBINPICK_BUILD_TESTS=OFF -DBINPICK_BUILD_BENCHMARKS=OFF >/dev/null
fi
ninja -C "$out" fuzzers
# seeds: what binpick writes itself
seeds="$out/seeds"
mkdir -p "$seeds"/{mesh-stl,mesh-ply,cloud-pcd,cloud-ply,feature-csv,model,grasps-json,cell-json,import-meta,mcap,cell-client,cell-server}
cp assets/parts/*.stl "$seeds/mesh-stl/"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' >"$seeds/mesh-ply/tri.ply"
printf '# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 0\n0.1 0.2 0.3\n' >"$seeds/cloud-pcd/two.pcd"
printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n0.1 0.2 0.3\n' >"$seeds/cloud-ply/two.ply"
printf 'n,sum_h,sum_d,h0,label\n3,0.1,0.05,1,success\n' >"$seeds/feature-csv/t.csv"
cp assets/parts/l_bracket.grasps.json "$seeds/grasps-json/db.json"
printf '{"format":"binpick-grasps","version":1,"grasps":[{"position":[0,0,0.1],"quaternion":[1,0,0,0],"grasp_opening":0.02}]}' >"$seeds/grasps-json/g.json"
printf '\1' >"$seeds/model/empty"
cp tests/data/model-svm.bpm tests/data/model-svm-grasp-record.bpm "$seeds/model/"
[ -f "$seeds/cell-json/cell.json" ] || printf '{"name":"c","simulated":true,"part":"l_bracket","num_parts":9,"bin":{"inner_x":0.17,"inner_y":0.14,"wall_height":0.08,"wall_thickness":0.01,"floor_thickness":0.01},"gripper":{},"camera":{"width":640,"height":480,"fx":570,"fy":570,"cx":319.5,"cy":239.5},"X_WC":{"translation":[0,0,0.6],"rotation":[1,0,0,0,-1,0,0,0,-1]},"digest":""}' >"$seeds/cell-json/cell.json"
cp tests/data/import-meta.json "$seeds/import-meta/"
cp tests/data/sample.mcap "$seeds/mcap/"
printf '\1' >"$seeds/cell-client/empty"
printf '' >"$seeds/cell-server/empty"
status=0
for t in "${targets[@]}"; do
  case "$t" in
    cell-client) exe=cell_client_fuzz ;;
    cell-server) exe=cell_server_fuzz ;;
    *) exe=readers_fuzz ;;
  esac
  corpus="$out/corpus/$t"
  crashes="$out/crashes/$t"
  mkdir -p "$corpus" "$crashes"
  echo "== $t: $seconds s"
  if ! BINPICK_FUZZ_READER="$t" ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1 \
      "$out/tests/fuzz/$exe" -max_total_time="$seconds" -rss_limit_mb=4096 -timeout=20 \
      -artifact_prefix="$crashes/" -print_final_stats=1 "$corpus" "$seeds/$t" 2>"$out/$t.log"; then
    echo "   CRASH: $(ls "$crashes" | head -1) (log: $out/$t.log)"
    status=1
  fi
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$out/$t.log" | sed 's/^/   /'
  grep -E "^#[0-9]+ *DONE" "$out/$t.log" | sed 's/^/   /' || true
done
exit $status
