#!/usr/bin/env bash
# Soak: every seeded test (each draws its inputs from `common::rng`) over N fresh seeds
# (default 20), one `cargo test` run per seed. A failure prints the seed to rerun with
# CASCATA_SEED=<seed> bash scripts/test.sh <test name>.
# Usage: bash scripts/soak.sh [seeds]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
n="${1:-20}"
mapfile -t tests < <(grep -ho 'common::rng("[A-Za-z0-9_]*")' tests/*.rs | sed 's/.*("\(.*\)")/\1/' | sort -u)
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
