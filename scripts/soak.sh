#!/usr/bin/env bash
# Soak: every seeded test over N fresh seeds (default 20), one `cargo test` run per seed. A
# seeded test draws its inputs from `common::rng(name)` (directly or through a helper) with its
# own name, so the seeded tests are those whose name stands quoted in their file. A failure
# prints the seed to rerun with CASCATA_SEED=<seed> bash scripts/test.sh <test name>.
# Usage: bash scripts/soak.sh [seeds]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
n="${1:-20}"
mapfile -t tests < <(for f in tests/*.rs; do
    grep -oE 'fn [a-z0-9_]+' "$f" | cut -c4- | sort -u | while read -r name; do
        if grep -q "\"$name\"" "$f"; then echo "$name"; fi
    done
done | sort -u)
echo "soak: ${#tests[@]} seeded tests x $n seeds"
cargo test --no-run -q
for k in $(seq 1 "$n"); do
    seed=$(( (RANDOM << 30) ^ (RANDOM << 15) ^ RANDOM ^ (k << 45) ))
    echo "soak: seed $k of $n: CASCATA_SEED=$seed"
    if ! CASCATA_SEED=$seed cargo test -q -- --exact "${tests[@]}" >/tmp/cascata-soak.log 2>&1; then
        grep -E "panicked|FAILED|failed" /tmp/cascata-soak.log | head -20
        echo "soak: FAILED with CASCATA_SEED=$seed (log: /tmp/cascata-soak.log)"
        exit 1
    fi
done
echo "soak: ${#tests[@]} seeded tests passed for $n seeds"
