#!/usr/bin/env bash
# The main job on the embedded defaults: builds rgvlmd, then inspects the bundled capture,
# resamples it and writes its joint positions, into ./out/.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
cargo build --release -q -p rgvlmd-app
bin="$CARGO_TARGET_DIR/release/rgvlmd"
mkdir -p out
"$bin" bvh info assets/motion/mocapbank_sample.bvh
"$bin" bvh resample assets/motion/mocapbank_sample.bvh --fps 60 --out out/sample_60fps.bvh
"$bin" bvh positions assets/motion/mocapbank_sample.bvh --out out/sample_positions.csv
