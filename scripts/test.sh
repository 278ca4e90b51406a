#!/usr/bin/env bash
# The whole test suite: real shaders on the first Vulkan adapter (lavapipe without a GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo test "$@"
