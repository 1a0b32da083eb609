#!/usr/bin/env bash
# Response time of `rgvlmd play` against the loopback NAO stand-in: the cold command (launch to
# the first gesture window and the first word) and the teaching turn of a `--tutor` session
# (a learner's line to the first gesture key and the first word of the answer), RUNS times per
# voice; see scripts/bench_play.py. Needs the set-up of scripts/setup.sh (the venv with qi).
# Usage: bash scripts/bench_play.sh [RUNS] [REPORT.md]  (with REPORT.md, the figures are also
# written there with the command, the date and the machine).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
python="${RGVLMD_QI_PYTHON:-${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}/venv/bin/python}"
cargo build -q -p rgvlmd-app --bin rgvlmd
report="${2:-}"
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
RGVLMD_QI_PYTHON="$python" "$python" scripts/bench_play.py "$CARGO_TARGET_DIR/debug/rgvlmd" "$runs" | tee "$out"
if [ -n "$report" ]; then
    mkdir -p "$(dirname "$report")"
    {
        echo "# Response time of rgvlmd play against the qi stand-in"
        echo
        echo "Written by \`bash scripts/bench_play.sh $runs $report\` on $(date -u +%Y-%m-%d) ($(uname -m), $(nproc) cores,"
        echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'))."
        echo "Cold command: launch of \`rgvlmd play --text LINE\` to the stand-in's first gesture window and first"
        echo "speech call. Teaching turn: in one \`rgvlmd play --tutor --listen stdin\` session per run, the robot"
        echo "idle, each of five learner lines written to standard input, to the answer's first gesture key"
        echo "and first word at the stand-in. Times are the stand-in's own timestamps."
        echo
        echo '```'
        cat "$out"
        echo '```'
    } > "$report.tmp"
    mv "$report.tmp" "$report"
fi
