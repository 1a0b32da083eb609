#!/usr/bin/env bash
# The main job on the embedded defaults, into ./out/: a learner's sentence (or the one given as
# arguments, e.g. `bash scripts/demo.sh --text "I don't get it"`) goes through affect, the
# teaching-act policy, the reasoner, espeak-ng speech, RAPID-Motion and NAO retargeting; the
# demo writes plan.json, speech.wav, gesture.bvh, nao.json, nao.py, side_by_side.png,
# preview.mp4 (side by side, with the speech) and report.md (every stage's decision and time).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh demo
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
# The dev profile compiles dependencies optimised and shares its cache with the tests. The demo
# needs neither the studio window nor rerun, which are half of the app's crates: the lean build
# leaves them out (`cargo build -p rgvlmd-app` builds the full rgvlmd).
if [ ! -x "$CARGO_TARGET_DIR/debug/rgvlmd" ]; then
    echo "demo: building rgvlmd; a first build takes about 15 minutes on 2 cores (cargo lists each" \
        "crate as it compiles it), later ones seconds. The cache is $CARGO_TARGET_DIR." >&2
fi
cargo build -p rgvlmd-app --no-default-features
"$CARGO_TARGET_DIR/debug/rgvlmd" demo --out out "$@" 2> >(grep -v XDG_RUNTIME_DIR >&2)
