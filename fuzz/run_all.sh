#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 600), JOBS at a time (default 2), on the seed
# corpora of fuzz/seeds.sh, and writes fuzz/report.md: per target the exec count, the corpus
# size and whether it crashed. Usage: bash fuzz/run_all.sh [SECONDS] [JOBS] [TARGET...]
# With targets named, only those run; the report is rebuilt from every target's latest log, each
# row with the date of its run.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
seconds=${1:-600}
jobs=${2:-2}
targets=(bvh_reader textgrid gentle_json word_tsv plan_json toml_configs urdf wav model_file hdf5_corpus csd)
chosen=("${targets[@]}")
if [ $# -gt 2 ]; then chosen=("${@:3}"); fi
logs=$here/logs
mkdir -p "$logs" "$here/artifacts"
run() {
  local t=$1
  mkdir -p "$here/corpus/$t" "$here/artifacts/$t"
  echo "commit $(git -C "$here" rev-parse --short HEAD)$(git -C "$here" diff --quiet HEAD -- ../engine || echo +changes)" > "$logs/$t.log"
  (cd "$here" && cargo +nightly fuzz run "$t" "corpus/$t" -- \
      -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=30 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1) >> "$logs/$t.log" 2>&1
  echo "$t exit $?" >> "$logs/$t.log"
}
running=0
for t in "${chosen[@]}"; do
  run "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
done
wait
{
  echo "# Fuzzing report"
  echo
  echo "Each target ran ${seconds} s (\`bash fuzz/run_all.sh $seconds $jobs [TARGET...]\`, cargo-fuzz"
  echo "with AddressSanitizer, rss limit 2048 MB, malloc limit 1024 MB) on $(nproc) cores; each row"
  echo "gives the time its run ended (UTC) and the commit it ran on."
  echo
  echo "| target | run ended | commit | execs | corpus entries | result |"
  echo "|---|---|---|---:|---:|---|"
  for t in "${targets[@]}"; do
    log=$logs/$t.log
    [ -f "$log" ] || { echo "| $t | never | | | | not run |"; continue; }
    ended=$(date -u -r "$log" +%Y-%m-%dT%H:%MZ)
    commit=$(grep -m1 -o 'commit [0-9a-f]*' "$log" | cut -d' ' -f2)
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    entries=$(ls "$here/corpus/$t" 2>/dev/null | wc -l)
    if grep -qx "$t exit 0" "$log"; then result="no crash"; else
      result="FAILED: $(grep -m1 -E 'ERROR|panicked|SUMMARY' "$log" | cut -c1-120)"; fi
    echo "| $t | $ended | ${commit:-?} | ${execs:-?} | $entries | $result |"
  done
} > "$here/report.md"
cat "$here/report.md"
