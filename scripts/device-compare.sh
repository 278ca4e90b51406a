#!/usr/bin/env bash
# Compares frame-benchmark binaries of two or more commits in one device call, alternated, so
# that every figure of a comparison comes from the same card in the same run (BENCHMARKS.md).
# Build here: `cargo bench --bench frame --no-run` at each commit, copying the binary it names
# into carry/<name>; carry .gl (../shared/scripts/vulkan-loader-debs.sh) and carry/.
# Usage on the device: ROUNDS=2 SIZES="65536 262144 1048576" bash scripts/device-compare.sh
#   "<env settings>" [more "<env settings>" ...] -- name [name ...]
# Each round runs every setting with every binary in turn; each run is capped by BENCH_TIMEOUT
# seconds (default 120). Logs go to $OUT/<round>-<setting>-<name>.log; the rows are printed last.
set -u
source "$(dirname "$0")/device-setup.sh"
settings=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do settings+=("$1"); shift; done
shift
names=("$@")
for round in $(seq 1 "${ROUNDS:-2}"); do
  for i in "${!settings[@]}"; do
    for name in "${names[@]}"; do
      log="$OUT/$round-$i-$name.log"
      echo "# ${settings[$i]} ./carry/$name ${SIZES:-}" >"$log"
      env ${settings[$i]} timeout "${BENCH_TIMEOUT:-120}" "./carry/$name" ${SIZES:-} >>"$log" 2>&1
      echo "# exit $?" >>"$log"
    done
  done
done
cat "$OUT/gpu.txt"
for log in "$OUT"/*.log; do
  echo "== $(basename "$log"): $(head -1 "$log")"
  grep -E ' N=[0-9]+ bodies=[0-9]+: |error|panicked|^# exit [^0]' "$log" | grep -v '^[|{]' |
    sed -E 's/, wall [^,]*,/,/; s/ \(\+ [0-9]+ us waiting, [0-9]+ us rapier\)//; s/, time debt [^,]*, most neighbours [0-9]+//'
done
