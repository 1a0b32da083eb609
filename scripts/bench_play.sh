#!/usr/bin/env bash
# First-window latency of `rgvlmd play` for a 21.8 s utterance, against the loopback NAO
# stand-in: from launching the command to the stand-in's timestamp of the first streamed
# angleInterpolation, RUNS times per voice (a fresh stand-in each run). Needs the set-up of
# scripts/setup.sh (the venv with qi). Usage: bash scripts/bench_play.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
python="${RGVLMD_QI_PYTHON:-${RGVLMD_CACHE:-$HOME/.cache/rgvlmd}/venv/bin/python}"
cargo build -q -p rgvlmd-app --bin rgvlmd
rgvlmd="$CARGO_TARGET_DIR/debug/rgvlmd"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for voice in project robot; do
    for run in $(seq 1 "$runs"); do
        log="$work/$voice-$run.jsonl"
        "$python" tests/interop/nao_standin.py "$log" >/dev/null 2>&1 &
        standin=$!
        while [ ! -f "$log.url" ]; do sleep 0.05; done
        sleep 0.5
        started="$(date +%s.%N)"
        RGVLMD_QI_PYTHON="$python" setsid "$rgvlmd" play --plan assets/plans/fractions_explanation.json \
            --voice "$voice" --robot "$(cat "$log.url")" >"$work/out" 2>&1 &
        player=$!
        # A streamed window has a list of key angles per joint: "args": [[names...], [[...
        until grep -q 'angleInterpolation", "args": \[\[[^]]*\], \[\[' "$log" 2>/dev/null; do sleep 0.05; done
        kill -INT "$player"
        wait "$player" || true
        "$python" - "$log" "$started" "$voice" <<'PY'
import json, sys
calls = [json.loads(line) for line in open(sys.argv[1])]
first = next(c for c in calls if c["method"] == "angleInterpolation" and isinstance(c["args"][2][0], list))
print("%s voice: first motion window at the stand-in %.0f ms after the request" % (sys.argv[3], (first["time"] - float(sys.argv[2])) * 1000))
PY
        kill "$standin"
        wait "$standin" 2>/dev/null || true
    done
done
