#!/usr/bin/env bash
# Writes assets/models/REPORT.md: the v2 corpus a model was trained on and how the model does
# on its test split, each figure with the command that printed it (the README and the model
# README quote their figures from this file only).
#
#   bash scripts/model_report.sh DATA.h5 NONE_MODEL [MODEL [LABEL OTHER_MODEL]]
#
# DATA.h5 is the packed corpus the model was trained on (see assets/models/README.md for the
# commands that make it), NONE_MODEL the `none`-conditioned baseline trained on it with the
# same settings, MODEL the model measured (default: the embedded default). RGVLMD names the
# binary (default: the dev build in the build cache); NOTE, if set, is a paragraph put under
# the title (what the models are, where they are). LABEL and OTHER_MODEL add the same two
# evaluations of another additive model (for example a longer training). TUNED, if set, holds
# the sampling options chosen on dev (e.g. "--guidance 2.5 --smoothing 0.7"): the report then
# shows the dev sweep and the test figures at those options.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:?usage: model_report.sh DATA.h5 NONE_MODEL [MODEL]}
none=${2:?usage: model_report.sh DATA.h5 NONE_MODEL [MODEL]}
model=${3:-}
label=${4:-}
other=${5:-}
bin=${RGVLMD:-${CARGO_TARGET_DIR:-$HOME/.cache/rgvlmd/target}/debug/rgvlmd}
out=assets/models/REPORT.md
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT

run() {
    # One section: the command as a reader would type it, then its output verbatim.
    local title=$1
    shift
    echo "running: $*" >&2
    {
        echo "## $title"
        echo
        echo '```'
        echo "\$ rgvlmd $*" | sed "s#$data#data.h5#g; s#$none#none.safetensors#g; s#${model:-@@}#model.safetensors#g; s#${other:-@@}#other.safetensors#g; s#${V1_DATA:-@@}#v1.h5#g"
        "$bin" "$@" 2>&1
        echo '```'
        echo
    } >>"$tmp"
}

{
    echo "# RAPID-Motion on the v2 corpus: the corpus and the model's evaluation"
    echo
    if [ -n "${NOTE:-}" ]; then
        echo "$NOTE"
        echo
    fi
    echo "Written by \`bash scripts/model_report.sh\` on $(date -u +%Y-%m-%d) ($(uname -m), $(nproc) cores,"
    echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'))."
    echo "Sections say which split they measure. Test holds speakers, voices, a topic and"
    echo "sentence frames no training clip has, and nothing was tuned on it: the corpus generator"
    echo "was tuned on dev, the sampling defaults are those of the v1 model"
    echo "(\`SampleOptions::default()\`, chosen on the first corpus), and the settings of the"
    echo "sections \"chosen on dev\" come from the dev sweep shown. Crossed: the eight acts in turn"
    echo "on random test speech; matched: each clip asked for its speech's own act."
    echo "Intervals are 95% bootstrap intervals over the clips of one trained model (one seed)."
    echo
} >"$tmp"

run "The corpus" corpus info "$data"
run "What the corpus gives away (dev, where the generator was tuned)" corpus probe "$data" --split dev
run "What the corpus gives away (test)" corpus probe "$data" --split test
model_args=()
if [ -n "$model" ]; then model_args=("$model"); fi
run "The additive model on test, crossed (sampling defaults)" motion eval "${model_args[@]}" --data "$data" --split test --clips 256
run "The additive model on test, crossed, temporal filter and seam easing off" motion eval "${model_args[@]}" --data "$data" --split test --clips 256 --smoothing 0 --seam-blend 0
run "The additive model on test, matched" motion eval "${model_args[@]}" --data "$data" --split test --clips 256 --protocol matched
if [ -n "${TUNED:-}" ]; then
    # Sampling settings chosen on dev from this sweep (TUNED holds them), then measured on test once.
    read -r -a tuned <<<"$TUNED"
    run "Sampling settings swept on dev (the additive model)" motion tune "${model_args[@]}" --data "$data" --clips 64 --guidance-grid 1,2.5,5 --smoothing-grid 0,0.7,1.4
    run "The additive model on test, crossed, at the settings chosen on dev" motion eval "${model_args[@]}" --data "$data" --split test --clips 256 "${tuned[@]}"
    run "The additive model on test, matched, at the settings chosen on dev" motion eval "${model_args[@]}" --data "$data" --split test --clips 256 --protocol matched "${tuned[@]}"
fi
run "The none baseline on test, crossed" motion eval "$none" --data "$data" --split test --clips 256
run "The none baseline on test, matched (it may infer the act from the words)" motion eval "$none" --data "$data" --split test --clips 256 --protocol matched
if [ -n "$other" ]; then
    run "$label on test (sampling defaults)" motion eval "$other" --data "$data" --split test --clips 256
    run "$label on test, temporal filter and seam easing off" motion eval "$other" --data "$data" --split test --clips 256 --smoothing 0 --seam-blend 0
fi
if [ -n "${V1_DATA:-}" ]; then
    # The embedded default (trained on the first corpus) on that corpus's held-out clips.
    run "The embedded default model on its own corpus (v1, held-out clips), crossed" motion eval --data "$V1_DATA" --clips 256
fi
run "Sampling speed of the additive model" motion bench "${model_args[@]}"
mv "$tmp" "$out"
trap - EXIT
echo "wrote $out" >&2
