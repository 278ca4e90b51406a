#!/usr/bin/env bash
# Main demo, headless: the faucet scene (a faucet pours into a basin with a drain; six bodies
# of five shapes and several densities drop into the stream). Writes PNG frames, per-frame
# metrics and the last frame's surface and particles to out/faucet/.
# Usage: bash scripts/demo.sh [frames]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
frames="${1:-150}"
cargo run --release --bin cascata -- run scenes/faucet.ron --frames "$frames" \
    --png out/faucet --every 10 --metrics out/faucet/metrics.json --export-ply out/faucet
