#!/usr/bin/env bash
# The main job on the embedded defaults, into ./out/: inspects the bundled real capture,
# retargets it to NAO within its limits (NAOqi JSON and a qi Python script, with the limit
# report), renders the human and the robot side by side, and resamples the clip.
# Later issues turn this into the full learner-to-gesture demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}"
# The dev profile compiles dependencies optimised and shares its cache with the tests.
cargo build -q -p rgvlmd-app
bin="$CARGO_TARGET_DIR/debug/rgvlmd"
clip=assets/motion/mocapbank_sample.bvh
mkdir -p out
"$bin" bvh info "$clip" | head -22
"$bin" retarget "$clip" --out out/nao.json --format naoqi
"$bin" retarget "$clip" --out out/nao.py --format python > /dev/null
"$bin" render "$clip" --frame 120 --out out/side_by_side.png --size 1280x720 2> >(grep -v XDG_RUNTIME_DIR >&2)
"$bin" bvh resample "$clip" --fps 60 --out out/sample_60fps.bvh
"$bin" bvh positions "$clip" --out out/sample_positions.csv
echo "demo: wrote $(ls out | tr '\n' ' ')"
