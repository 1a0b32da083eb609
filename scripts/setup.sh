#!/usr/bin/env bash
# Installs what the project's tests and demo need on a Debian/Ubuntu machine:
# Debian packages (apt) and a Python virtual environment with the interop readers.
# Safe to run again: it installs only what is missing.
set -euo pipefail

CACHE="${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}"
VENV="$CACHE/venv"
APT_PACKAGES=(blender espeak-ng ffmpeg python3-venv liburdfdom-tools mesa-vulkan-drivers libvulkan1 libhdf5-dev pkg-config)

if ! command -v cargo >/dev/null 2>&1; then
    echo "error: cargo not found; install the Rust toolchain (rustup, Rust 1.95 or newer) first" >&2
    exit 1
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
missing=()
for p in "${APT_PACKAGES[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    echo "setup: installing Debian packages: ${missing[*]}"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating Python environment in $VENV"
    mkdir -p "$CACHE"
    python3 -m venv "$VENV"
fi
if ! "$VENV/bin/python" -c "import bvh" >/dev/null 2>&1; then
    "$VENV/bin/pip" install -q --disable-pip-version-check bvh==0.3
fi
if ! "$VENV/bin/python" -c "import python_speech_features, scipy" >/dev/null 2>&1; then
    "$VENV/bin/pip" install -q --disable-pip-version-check numpy scipy python_speech_features==0.6
fi
if ! "$VENV/bin/python" -c "import qi" >/dev/null 2>&1; then
    "$VENV/bin/pip" install -q --disable-pip-version-check qi==3.1.5
fi
if ! "$VENV/bin/python" -c "import rerun" >/dev/null 2>&1; then
    "$VENV/bin/pip" install -q --disable-pip-version-check rerun-sdk==0.36.3
fi
echo "setup: done"
