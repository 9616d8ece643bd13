#!/usr/bin/env bash
# The full benchmark of docs/BENCHMARKS.md at the default settings: P1 and
# P1-partial on the ModelNet40 classes the shipped model never saw, P2 simulated
# scans at 45/90/180 deg, P3 on the Stanford bunny scans at 45 and 180 deg, P4
# simulated depth-camera frames at any pose; then the plots.
#   bench/run-all.sh [BUILD_DIR] [OUT_DIR]     (defaults: build/release, docs/bench)
# Needs ../shared/data (development data, not shipped); a protocol whose data is
# missing is skipped with a message.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
out=${2:-docs/bench}
bench="$build/bench/r3pm-bench"
[[ -x "$bench" ]] || { echo "run-all: $bench not built (cmake --build $build --target r3pm-bench)" >&2; exit 2; }
mkdir -p "$out"
modelnet=../shared/data/modelnet40_train
held_out=airplane,bathtub,car,chair,guitar,lamp,person,toilet  # r3pm-train's default --holdout-classes
start=$(date +%s)

run() {  # name, then r3pm-bench arguments
  local name=$1; shift
  echo "== $name: r3pm-bench $*" >&2
  "$bench" "$@" --json "$out/$name.json" --markdown "$out/$name.md" > /dev/null
}

if [[ -d $modelnet ]]; then
  run p1 --protocol p1 --data "$modelnet" --classes "$held_out" --seeds 7
  run p1-partial --protocol p1-partial --data "$modelnet" --classes "$held_out" --seeds 7
else
  echo "run-all: $modelnet not present: P1 and P1-partial skipped" >&2
fi
for rot in 45 90 180; do
  run "p2-$rot" --protocol p2 --data generated:2000000:100 --rotation "$rot" --dump "$out/pair-p2-$rot"  # own data: pictures may be published
done
if [[ -d ../shared/data/stanford_bunny ]]; then
  run p3-bunny --protocol p3 --data bench/manifests/stanford_bunny.json --seeds 7
  run p3-bunny-180 --protocol p3 --data bench/manifests/stanford_bunny.json --seeds 7 --rotation 180
else
  echo "run-all: ../shared/data/stanford_bunny not present: P3 skipped" >&2
fi
run p4 --protocol p4 --data generated:5000000:200 --wrong-part  # any pose; each frame also against another part
run inspection --protocol inspection --data generated:9000000:5  # parts with known defects
for n in 256 1024; do  # the time-vs-points plot; 512 is the P2-45 run above
  run "p2-45-n$n" --protocol p2 --data generated:2000000:100 --points "$n" --methods r3pm,r3pm+gicp
done

plots=bench/plots.py
/usr/bin/python3 $plots success "$out/success-vs-rotation-p2.png" "$out"/p2-45.json "$out"/p2-90.json "$out"/p2-180.json
[[ -f $out/p1-partial.json ]] && /usr/bin/python3 $plots success "$out/success-vs-rotation-p1-partial.png" "$out/p1-partial.json"
/usr/bin/python3 $plots timing "$out/time-vs-points.png" "$out"/p2-45-n256.json "$out"/p2-45.json "$out"/p2-45-n1024.json
/usr/bin/python3 $plots pair "$out/registration-p2.png" "$out/pair-p2-45"
echo "run-all: done in $(( $(date +%s) - start )) s; reports in $out" >&2
