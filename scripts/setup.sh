#!/usr/bin/env bash
# Prepares a fresh Debian machine (as root) for cascata: installs Mesa's lavapipe (a Vulkan
# driver on the CPU) when no Vulkan driver is present, and sets the build cache and runtime
# directory. Sourced by scripts/demo.sh and scripts/test.sh.
set -euo pipefail
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/cascata-target}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# A driver manifest in any of the loader's directories (ls of all three failed whenever one
# was missing, so apt ran every time) and the loader itself.
have_icd() {
    local d
    for d in /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d; do
        if compgen -G "$d/*.json" >/dev/null; then
            ldconfig -p | grep libvulkan.so.1 >/dev/null
            return
        fi
    done
    return 1
}
if ! have_icd; then
    echo "setup: no Vulkan driver found, installing lavapipe (mesa-vulkan-drivers)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi
command -v cargo >/dev/null || { echo "setup: cargo (Rust 1.95) is required"; exit 1; }
