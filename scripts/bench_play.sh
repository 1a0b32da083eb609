#!/usr/bin/env bash
# Response time of `rgvlmd play` against the loopback NAO stand-in: the cold command (launch to
# the first gesture window and the first word) and the teaching turn of a `--tutor` session
# (a learner's line to the first gesture key and the first word of the answer), RUNS times per
# voice; see scripts/bench_play.py. Needs the set-up of scripts/setup.sh (the venv with qi).
# Usage: bash scripts/bench_play.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
python="${RGVLMD_QI_PYTHON:-${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}/venv/bin/python}"
cargo build -q -p rgvlmd-app --bin rgvlmd
RGVLMD_QI_PYTHON="$python" "$python" scripts/bench_play.py "$CARGO_TARGET_DIR/debug/rgvlmd" "$runs"
