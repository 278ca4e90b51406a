#!/usr/bin/env bash
# Soak: every seeded test over N fresh seeds (default 20). A seeded test draws its inputs from
# `common::rng(name)` (directly or through a helper) with its own name, so the seeded tests are
# those whose name stands quoted in their file. The test binaries are built once and copied
# aside, so editing the tree while a soak runs does not change what it runs. A failure prints
# the seed to rerun with CASCATA_SEED=<seed> bash scripts/test.sh <test name>.
# Usage: bash scripts/soak.sh [seeds]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
n="${1:-20}"
mapfile -t tests < <(for f in tests/*.rs; do
    grep -oE 'fn [a-z0-9_]+' "$f" | cut -c4- | sort -u | while read -r name; do
        # A test run under both solvers (`common::both_solvers!`) is `name::wcsph`, `name::pbf`.
        if grep -q "\"$name\"" "$f"; then echo "$name"; echo "$name::wcsph"; echo "$name::pbf"; fi
    done
done | sort -u)
bin=$(mktemp -d)
# The copies are about 5 GB a run: gone when the soak ends, however it ends.
trap 'rm -rf "$bin"' EXIT
# Test harnesses only (the `cascata` binary is built for the tests too, and is no harness).
cargo test --no-run --tests --message-format=json 2>/dev/null |
    grep -oE '"executable":"[^"]+/deps/[^"]+"' | cut -d'"' -f4 | while read -r exe; do cp "$exe" "$bin/"; done
echo "soak: ${#tests[@]} seeded tests x $n seeds ($(ls "$bin" | wc -l) test binaries in $bin)"
log=/tmp/cascata-soak.log
for k in $(seq 1 "$n"); do
    seed=$(( (RANDOM << 30) ^ (RANDOM << 15) ^ RANDOM ^ (k << 45) ))
    echo "soak: seed $k of $n: CASCATA_SEED=$seed"
    for exe in "$bin"/*; do
        if ! CASCATA_SEED=$seed "$exe" -q --exact "${tests[@]}" >"$log" 2>&1; then
            grep -E "panicked|FAILED|failed" "$log" | head -20
            echo "soak: FAILED in $(basename "$exe") with CASCATA_SEED=$seed (log: $log)"
            exit 1
        fi
    done
done
echo "soak: ${#tests[@]} seeded tests passed for $n seeds"
