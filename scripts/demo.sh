#!/usr/bin/env bash
# Main demo: a headless dam break that prints per-frame statistics.
# Usage: bash scripts/demo.sh [frames] [particles]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo run --release --example dam_break -- "$@"
