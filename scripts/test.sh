#!/usr/bin/env bash
# Does all set-up, then runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh test
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
export RGVLMD_PYTHON="${RGVLMD_PYTHON:-${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}/venv/bin/python}"
if [ -z "${RGVLMD_SHARED:-}" ] && [ -d ../shared ]; then
    export RGVLMD_SHARED="$(cd ../shared && pwd)"
fi
# The lean rgvlmd that scripts/demo.sh builds (no studio window, no rerun) must keep compiling;
# a check, not a build: its dependencies differ in features from the full build's, and checking
# them costs a few minutes where building them costs a quarter of an hour.
if [ ! -d "$CARGO_TARGET_DIR/debug/deps" ]; then
    echo "test: building the workspace and its tests; a first build takes about 40 minutes on 2" \
        "cores (cargo lists each crate as it compiles it). The cache is $CARGO_TARGET_DIR." >&2
fi
echo "test: checking the lean build (no studio window, no rerun)" >&2
cargo check -p rgvlmd-app --no-default-features --lib --bins
cargo test --workspace --all-targets
# The GPU training path: one step through burn's wgpu backend, on Mesa's software Vulkan driver
# (setup installs it for the renderer), against the CPU kernel's step. Its own build of the
# engine with the `wgpu` feature adds about ten minutes to a first run, nothing to a warm one.
echo "test: a training step on burn's wgpu backend (software Vulkan)" >&2
cargo test -p rgvlmd-model --features wgpu --lib \
    kernel_train::tests::a_training_step_on_burns_wgpu_backend_matches_the_cpu_kernel
