#!/usr/bin/env bash
# A fuzzing campaign: fuzz/run.sh [seconds per target] [target ...] (default 600 s, every target).
# Needs the fuzz build (make build PRESET=fuzz). Each target starts from its kept corpus and
# regressions; new inputs go to build/fuzz/fuzz/new/<target>, crashes to build/fuzz/fuzz/artifacts/.
# Prints one line per target (seconds, executions, corpus) and fails on the first crash, leak or report.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
shift || true
bin=build/fuzz/fuzz
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(fuzz_brep_json fuzz_brep_builder fuzz_scenario fuzz_observations fuzz_depth_png fuzz_pcd fuzz_loaders)
fi
mkdir -p "$bin/artifacts"
for t in "${targets[@]}"; do
  mkdir -p "$bin/new/$t"
  dirs=("$bin/new/$t" "fuzz/corpus/$t")
  [ -d "fuzz/regressions/$t" ] && dirs+=("fuzz/regressions/$t")
  dict=()
  [ -f "fuzz/$t.dict" ] && dict=("-dict=fuzz/$t.dict")
  log="$bin/$t.log"
  rc=0
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$bin/$t" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 ${dict[@]+"${dict[@]}"} \
    -artifact_prefix="$bin/artifacts/$t-" "${dirs[@]}" >"$log" 2>&1 || rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  echo "$t: ${secs} s, ${execs} executions, coverage ${cov}, $(ls "$bin/new/$t" | wc -l) new corpus files, exit $rc"
  if [ "$rc" != 0 ]; then
    grep -E "ERROR|SUMMARY|broken promise|terminate|Test unit written" "$log" | head -20
    exit "$rc"
  fi
done
