#!/usr/bin/env bash
# Installs what the project needs on a Debian/Ubuntu machine. Safe to run again: it installs
# only what is missing. Usage: bash scripts/setup.sh [demo|test]   (default: test)
#   demo  what `rgvlmd demo` needs: espeak-ng (speech), the Vulkan software renderer (the
#         side-by-side picture), ffmpeg (the preview video), HDF5 and pkg-config (to build
#         it). The demo's lean build has no studio window, so no sound library.
#   test  the demo's, plus the ALSA headers (the full build's studio sound) and the interop
#         tools the tests compare against (blender, urdfdom, Python's bvh, scipy,
#         python_speech_features, qi, rerun-sdk) in a virtual environment under ~/.cache/rgvlmd.
set -euo pipefail

MODE="${1:-test}"
CACHE="${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}"
VENV="$CACHE/venv"
DEMO_PACKAGES=(espeak-ng mesa-vulkan-drivers libvulkan1 ffmpeg libhdf5-dev pkg-config)
TEST_PACKAGES=(libasound2-dev blender python3-venv liburdfdom-tools)
case "$MODE" in
    demo) APT_PACKAGES=("${DEMO_PACKAGES[@]}") ;;
    test) APT_PACKAGES=("${DEMO_PACKAGES[@]}" "${TEST_PACKAGES[@]}") ;;
    *) echo "error: unknown set-up $MODE; expected demo or test" >&2; exit 2 ;;
esac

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
if [ "$MODE" = demo ]; then
    echo "setup: done (demo)"
    exit 0
fi

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating Python environment in $VENV"
    mkdir -p "$CACHE"
    python3 -m venv "$VENV"
fi
pip_install() {
    "$VENV/bin/pip" install -q --disable-pip-version-check "$@"
}
"$VENV/bin/python" -c "import bvh" >/dev/null 2>&1 || pip_install bvh==0.3
"$VENV/bin/python" -c "import python_speech_features, scipy" >/dev/null 2>&1 ||
    pip_install numpy scipy python_speech_features==0.6
if ! "$VENV/bin/python" -c "import qi" >/dev/null 2>&1; then
    # qi publishes wheels for CPython 3.8 to 3.12 only.
    version="$("$VENV/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
    if ! "$VENV/bin/python" -c 'import sys; sys.exit(not ((3, 8) <= sys.version_info[:2] <= (3, 12)))'; then
        echo "error: the qi package (the NAO stand-in the play tests use) has wheels for Python 3.8 to 3.12; $VENV uses Python $version. Install python3.12 and remove $VENV, or set RGVLMD_CACHE to a folder whose venv uses it." >&2
        exit 1
    fi
    pip_install qi==3.1.5
fi
"$VENV/bin/python" -c "import rerun" >/dev/null 2>&1 || pip_install rerun-sdk==0.36.3
echo "setup: done"
